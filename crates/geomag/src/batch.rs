//! The body of [`Model::field_many`]: points grouped by time segment, so that
//! a pack of `L` points shares the coefficients, and synthesised `L` at a
//! time with the same code as one point.

use crate::lanes::Pack;
use crate::synth::{self, Spherical};
use crate::{DecimalYear, FieldNed, Geodetic, MagneticField, Model};

/// Points sorted by segment at a time, on the stack. Large enough that a
/// segment's last, partly filled pack is a small share of its points when
/// the dates are spread over IGRF's 27 segments.
const BLOCK: usize = 1024;

/// Counting sort handles a block whose segments span at most this many;
/// wider spans take the comparison sort.
const COUNTED_SEGMENTS: usize = 64;

/// Evaluates every point with packs of `L` lanes. Dates must have been
/// checked against the model's validity.
#[inline(always)]
pub(crate) fn field_many<const L: usize>(
    model: &Model,
    positions: &[Geodetic],
    times: &[DecimalYear],
    out: &mut [MagneticField],
) {
    let blocks = positions
        .chunks(BLOCK)
        .zip(times.chunks(BLOCK))
        .zip(out.chunks_mut(BLOCK));
    for ((positions, times), out) in blocks {
        block::<L>(model, positions, times, out);
    }
}

#[inline(always)]
fn block<const L: usize>(
    model: &Model,
    positions: &[Geodetic],
    times: &[DecimalYear],
    out: &mut [MagneticField],
) {
    let n = positions.len();
    let mut seg = [0u32; BLOCK];
    for (s, t) in seg.iter_mut().zip(times) {
        // Checked by the caller; a failure here would be a bug.
        *s = model.segment(t.value()).unwrap_or(0) as u32;
    }
    let seg = &seg[..n];
    let mut order = [0u16; BLOCK];
    let order = sort_by_segment(seg, &mut order[..n]);

    let mut start = 0;
    while start < n {
        let s = seg[usize::from(order[start])];
        let end = start + order[start..].partition_point(|&i| seg[usize::from(i)] == s);
        let (coeffs, degree, seg_start) = model.segment_coeffs(s as usize);
        for pack in order[start..end].chunks(L) {
            // A partly filled pack repeats its last point in the spare lanes.
            let lane = |j: usize| usize::from(pack[j.min(pack.len() - 1)]);
            let mut trig = [Pack([0.0; L]); 4];
            let (mut h, mut dt) = (Pack([0.0; L]), Pack([0.0; L]));
            for j in 0..L {
                let i = lane(j);
                let tr = synth::trig(&positions[i]);
                for (v, t) in trig.iter_mut().zip(tr) {
                    v.0[j] = t;
                }
                h.0[j] = positions[i].height_km();
                dt.0[j] = times[i].value() - seg_start;
            }
            let at = Spherical::new(trig, h);
            let (b, sv) = synth::synthesize(coeffs, &model.legendre, degree, dt, &at);
            for (j, &i) in pack.iter().enumerate() {
                out[usize::from(i)] = MagneticField::from_ned(FieldNed {
                    b_ned_nt: b.map(|v| v.0[j]),
                    sv_ned_nt_per_yr: sv.map(|v| v.0[j]),
                });
            }
        }
        start = end;
    }
}

/// Fills `order` with `0..seg.len()` sorted by segment (stable for the
/// counting sort, which is what nearly every block takes).
#[inline(always)]
fn sort_by_segment<'a>(seg: &[u32], order: &'a mut [u16]) -> &'a [u16] {
    let (lo, hi) = seg
        .iter()
        .fold((u32::MAX, 0), |(lo, hi), &s| (lo.min(s), hi.max(s)));
    if seg.is_empty() || lo == hi {
        for (i, o) in order.iter_mut().enumerate() {
            *o = i as u16;
        }
    } else if ((hi - lo) as usize) < COUNTED_SEGMENTS {
        let mut next = [0u16; COUNTED_SEGMENTS + 1];
        for &s in seg {
            next[(s - lo) as usize + 1] += 1;
        }
        for k in 1..next.len() {
            next[k] += next[k - 1];
        }
        for (i, &s) in seg.iter().enumerate() {
            let at = &mut next[(s - lo) as usize];
            order[usize::from(*at)] = i as u16;
            *at += 1;
        }
    } else {
        for (i, o) in order.iter_mut().enumerate() {
            *o = i as u16;
        }
        order.sort_unstable_by_key(|&i| seg[usize::from(i)]);
    }
    order
}

#[cfg(test)]
mod tests {
    use crate::simd::{available, field_many_on};
    use crate::{DecimalYear, Geodetic, MagneticField, Model};
    use proptest::prelude::*;

    fn bits(b: &MagneticField) -> [u64; 14] {
        [
            b.x_nt,
            b.y_nt,
            b.z_nt,
            b.h_nt,
            b.f_nt,
            b.d_deg,
            b.i_deg,
            b.dx_nt_per_yr,
            b.dy_nt_per_yr,
            b.dz_nt_per_yr,
            b.dh_nt_per_yr,
            b.df_nt_per_yr,
            b.dd_deg_per_yr,
            b.di_deg_per_yr,
        ]
        .map(f64::to_bits)
    }

    /// Every path this CPU has, and the dispatched call, against
    /// [`Model::field`] point by point, bit for bit.
    fn check_all_paths(model: &Model, points: &[(f64, f64, f64, f64)]) -> Result<(), String> {
        let positions: Vec<Geodetic> = points
            .iter()
            .map(|&(lat, lon, h, _)| Geodetic::new(lat, lon, h).unwrap())
            .collect();
        let times: Vec<DecimalYear> = points
            .iter()
            .map(|p| DecimalYear::new(p.3).unwrap())
            .collect();
        let want: Vec<_> = positions
            .iter()
            .zip(&times)
            .map(|(p, &t)| bits(&model.field(p, t).unwrap()))
            .collect();
        let mut out = vec![MagneticField::default(); points.len()];
        model.field_many(&positions, &times, &mut out).unwrap();
        let mut runs = vec![("dispatched".to_string(), out)];
        for path in available() {
            let mut out = vec![MagneticField::default(); points.len()];
            field_many_on(path, model, &positions, &times, &mut out);
            runs.push((format!("{path:?}"), out));
        }
        for (name, out) in &runs {
            for (i, (got, want)) in out.iter().zip(&want).enumerate() {
                if bits(got) != *want {
                    return Err(format!("{name}: point {i} {:?}: {got:?}", points[i]));
                }
            }
        }
        Ok(())
    }

    /// A point: latitude with the poles and their neighbours often, any
    /// longitude, a height over the whole range, a date over the whole model
    /// with its segment boundaries and ends often.
    fn point(valid: (f64, f64), epochs: Vec<f64>) -> impl Strategy<Value = (f64, f64, f64, f64)> {
        let lat = prop_oneof![
            Just(90.0),
            Just(-90.0),
            Just(89.999_999_9),
            -90.0f64..=90.0,
            -90.0f64..=90.0,
        ];
        let t = prop_oneof![
            3 => valid.0..=valid.1,
            1 => proptest::sample::select(epochs),
        ];
        (
            lat,
            -720.0f64..720.0,
            crate::MIN_HEIGHT_KM..=crate::MAX_HEIGHT_KM,
            t,
        )
    }

    fn epochs(model: &Model) -> Vec<f64> {
        let (a, b) = model.validity();
        let mut e: Vec<f64> = model.seg_start.iter().copied().collect();
        e.extend([a, b]);
        e
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn igrf14_paths_match_the_scalar_path(
            points in proptest::collection::vec(point((1900.0, 2030.0), epochs(&Model::igrf14())), 0..80)
        ) {
            prop_assert_eq!(check_all_paths(&Model::igrf14(), &points), Ok(()));
        }

        #[test]
        fn wmm2025_paths_match_the_scalar_path(
            points in proptest::collection::vec(point((2025.0, 2030.0), epochs(&Model::wmm2025())), 0..40)
        ) {
            prop_assert_eq!(check_all_paths(&Model::wmm2025(), &points), Ok(()));
        }
    }

    /// Several blocks, and a model with more segments than the counting sort
    /// takes (the comparison-sort branch).
    #[test]
    fn many_blocks_and_many_segments_match_the_scalar_path() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut u = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let epochs: Vec<String> = (0..100).map(|k| format!("{}.0", 1800 + k)).collect();
        let row = |n: i32, m: i32| {
            let v: Vec<String> = (0..100)
                .map(|k| format!("{}", (n * 1000 + m * 37 + k * (m + 3)) as f64))
                .collect();
            format!("{n} {m} {}\n", v.join(" "))
        };
        let mut shc = format!("1 2 100 2 1\n {}\n", epochs.join(" "));
        for n in 1..=2 {
            shc.push_str(&row(n, 0));
            for m in 1..=n {
                shc.push_str(&row(n, m));
                shc.push_str(&row(n, -m));
            }
        }
        let long = Model::parse_shc(&shc).unwrap();
        for model in [Model::igrf14(), long] {
            let (a, b) = model.validity();
            let points: Vec<_> = (0..2500)
                .map(|_| {
                    let lat = (2.0 * u() - 1.0).asin().to_degrees();
                    (lat, 360.0 * u() - 180.0, 10.0 * u(), a + (b - a) * u())
                })
                .collect();
            assert_eq!(check_all_paths(&model, &points), Ok(()));
            // Sorted dates: whole blocks in one segment.
            let mut sorted = points.clone();
            sorted.sort_by(|p, q| p.3.total_cmp(&q.3));
            assert_eq!(check_all_paths(&model, &sorted), Ok(()));
        }
    }

    #[test]
    fn errors_leave_the_output_alone() {
        use crate::{FieldManyError, GeomagError};
        let model = Model::igrf14();
        let p = [Geodetic::new(0.0, 0.0, 0.0).unwrap(); 3];
        let t = [2000.0, 2031.0, 1800.0].map(|t| DecimalYear::new(t).unwrap());
        let mut out = [MagneticField::default(); 3];
        assert_eq!(
            model.field_many(&p, &t, &mut out),
            Err(FieldManyError::Point {
                index: 1,
                source: GeomagError::DateOutsideModel {
                    year: 2031.0,
                    valid_from: 1900.0,
                    valid_to: 2030.0
                }
            })
        );
        assert_eq!(out, [MagneticField::default(); 3]);
        assert_eq!(
            model.field_many(&p, &t[..2], &mut out),
            Err(FieldManyError::LengthMismatch {
                positions: 3,
                times: 2,
                outputs: 3
            })
        );
    }
}
