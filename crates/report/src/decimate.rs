//! Reduce what is drawn, never what is measured: a figure a few hundred
//! pixels wide cannot show more than a few points per pixel column.

/// A polyline broken where the data has gaps.
pub(crate) type Segments = Vec<Vec<(f64, f64)>>;

/// One pixel column's first, lowest, highest and last point, with their order.
type Bucket = Option<(usize, [(usize, (f64, f64)); 4])>;

/// M4 decimation: per pixel column keep the first, lowest, highest and last
/// point, in time order. The drawn line then covers exactly the pixels the
/// full series would, with at most 4 points per column.
///
/// `points` yields `(x, y)` in drawing order; a non-finite `y` (or `x`) ends
/// the current segment, as does `breaks(prev_y, y)` (e.g. heading wrapping
/// from 359 to 0 degrees). Points outside `x_range` are skipped.
pub(crate) fn envelope(
    points: impl Iterator<Item = (f64, f64)>,
    x_range: (f64, f64),
    columns: usize,
    breaks: impl Fn(f64, f64) -> bool,
) -> Segments {
    let (x0, x1) = x_range;
    let span = x1 - x0;
    let columns = columns.max(1);
    let col_of = |x: f64| -> usize {
        if span > 0.0 {
            (((x - x0) / span) * columns as f64).clamp(0.0, (columns - 1) as f64) as usize
        } else {
            0
        }
    };
    let mut out: Segments = Vec::new();
    let mut seg: Vec<(f64, f64)> = Vec::new();
    // Current column's bucket: column, first, min, max, last (with order index).
    let mut bucket: Bucket = None;
    let mut prev_y: Option<f64> = None;

    fn flush(bucket: &mut Bucket, seg: &mut Vec<(f64, f64)>) {
        if let Some((_, mut pts)) = bucket.take() {
            pts.sort_by_key(|p| p.0);
            let mut last_idx = usize::MAX;
            for (idx, p) in pts {
                if idx != last_idx {
                    seg.push(p);
                    last_idx = idx;
                }
            }
        }
    }

    for (i, (x, y)) in points.enumerate() {
        let finite = x.is_finite() && y.is_finite();
        if !finite || prev_y.is_some_and(|p| breaks(p, y)) {
            flush(&mut bucket, &mut seg);
            if !seg.is_empty() {
                out.push(std::mem::take(&mut seg));
            }
            prev_y = None;
            if !finite {
                continue;
            }
        }
        if x < x0 || x > x1 {
            continue;
        }
        prev_y = Some(y);
        let c = col_of(x);
        match &mut bucket {
            Some((col, pts)) if *col == c => {
                if y < pts[1].1 .1 {
                    pts[1] = (i, (x, y));
                }
                if y > pts[2].1 .1 {
                    pts[2] = (i, (x, y));
                }
                pts[3] = (i, (x, y));
            }
            _ => {
                flush(&mut bucket, &mut seg);
                bucket = Some((c, [(i, (x, y)); 4]));
            }
        }
    }
    flush(&mut bucket, &mut seg);
    if !seg.is_empty() {
        out.push(seg);
    }
    out
}

/// Keep one point per `cell`-pixel square of a `(width, height)` pixel plot:
/// the one with the largest `v` (so the worst error in a cell stays visible).
/// Output is sorted by ascending `v`, so the largest values are drawn last,
/// on top. Non-finite points are skipped.
pub(crate) fn grid(
    points: impl Iterator<Item = (f64, f64, f64)>,
    x_range: (f64, f64),
    y_range: (f64, f64),
    (width, height): (u32, u32),
    cell: u32,
) -> Vec<(f64, f64, f64)> {
    let cell = cell.max(1);
    let nx = (width / cell).max(1) as usize;
    let ny = (height / cell).max(1) as usize;
    let mut best: Vec<Option<(f64, f64, f64)>> = vec![None; nx * ny];
    let index = |v: f64, (lo, hi): (f64, f64), n: usize| -> usize {
        if hi > lo {
            (((v - lo) / (hi - lo)) * n as f64).clamp(0.0, (n - 1) as f64) as usize
        } else {
            0
        }
    };
    for (x, y, v) in points {
        if !(x.is_finite() && y.is_finite() && v.is_finite()) {
            continue;
        }
        let k = index(y, y_range, ny) * nx + index(x, x_range, nx);
        match best[k] {
            Some(b) if b.2 >= v => {}
            _ => best[k] = Some((x, y, v)),
        }
    }
    let mut out: Vec<_> = best.into_iter().flatten().collect();
    out.sort_by(|a, b| a.2.total_cmp(&b.2));
    out
}

/// `(min, max)` of the finite values, padded by `pad` of the span on each
/// side; a constant or empty series gets a small symmetric span so the axis
/// is still drawable.
pub(crate) fn padded_range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let half = (lo.abs() * 1e-3).max(1e-9);
        return (lo - half, hi + half);
    }
    (lo - pad * span, hi + pad * span)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn flat(s: &Segments) -> Vec<(f64, f64)> {
        s.iter().flatten().copied().collect()
    }

    proptest! {
        /// The envelope keeps every column's extremes: the drawn min and max
        /// equal the data's, and it never has more than 4 points a column.
        #[test]
        fn envelope_keeps_extremes(ys in prop::collection::vec(-1e3f64..1e3, 1..3000), cols in 1usize..400) {
            let n = ys.len();
            let pts = ys.iter().enumerate().map(|(i, &y)| (i as f64, y));
            let seg = envelope(pts, (0.0, (n - 1) as f64), cols, |_, _| false);
            let drawn = flat(&seg);
            prop_assert!(drawn.len() <= 4 * cols);
            let min = ys.iter().copied().fold(f64::INFINITY, f64::min);
            let max = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let dmin = drawn.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            let dmax = drawn.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            prop_assert_eq!(min.to_bits(), dmin.to_bits());
            prop_assert_eq!(max.to_bits(), dmax.to_bits());
            // Time order is preserved.
            prop_assert!(drawn.windows(2).all(|w| w[0].0 <= w[1].0));
        }

        /// Grid decimation keeps the largest value and at most one point a cell.
        #[test]
        fn grid_keeps_largest(vs in prop::collection::vec((0f64..1.0, 0f64..1.0, 0f64..10.0), 1..2000)) {
            let kept = grid(vs.iter().copied(), (0.0, 1.0), (0.0, 1.0), (100, 100), 10);
            prop_assert!(kept.len() <= 100);
            let max = vs.iter().map(|p| p.2).fold(f64::NEG_INFINITY, f64::max);
            prop_assert_eq!(kept.last().map(|p| p.2.to_bits()), Some(max.to_bits()));
        }
    }

    #[test]
    fn gaps_split_segments() {
        let ys = [1.0, 2.0, f64::NAN, 3.0, 4.0];
        let pts = ys.iter().enumerate().map(|(i, &y)| (i as f64, y));
        let seg = envelope(pts, (0.0, 4.0), 100, |_, _| false);
        assert_eq!(
            seg,
            vec![vec![(0.0, 1.0), (1.0, 2.0)], vec![(3.0, 3.0), (4.0, 4.0)]]
        );
    }

    #[test]
    fn wrap_breaks_segments() {
        let ys = [350.0, 359.0, 2.0, 10.0];
        let pts = ys.iter().enumerate().map(|(i, &y)| (i as f64, y));
        let seg = envelope(pts, (0.0, 3.0), 100, |a: f64, b: f64| (a - b).abs() > 180.0);
        assert_eq!(seg.len(), 2);
    }

    #[test]
    fn constant_range_is_drawable() {
        let (lo, hi) = padded_range([0.5, 0.5].into_iter(), 0.05);
        assert!(lo < 0.5 && hi > 0.5);
        assert_eq!(padded_range(std::iter::empty(), 0.05), (-1.0, 1.0));
    }
}
