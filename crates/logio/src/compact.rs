//! Compact column storage for [`crate::SensorLog`]: fewer bytes a row, the
//! same bits back.
//!
//! - [`Vec3Column`], the magnetometer: three `i32` decimal mantissas a row
//!   (12 B) when every value is one, else three `f64` (24 B).
//! - [`SparseColumn`], GPS speed and course: only the rows that hold a
//!   value (8 B each) when they are fewer than half the rows, else an `f32`
//!   a row (4 B).
//! - [`RunColumn`], the section label: one entry per run of equal labels.
//!
//! On the route driven to 10,000,000 rows (speed and course on about one
//! row in twelve, two labelled stretches) the three take 13.3 B a row where
//! plain vectors took 34. A log whose label changes on every row would take
//! 6 B a row for it instead of 2.

/// Decimals tried for a [`Vec3Column`]: `10^9 * 2.1` still fits an `i32`.
const MAX_DECIMALS: u32 = 9;
const POW10: [f64; MAX_DECIMALS as usize + 1] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9];
/// The mantissa that stands for -0.0 (never the mantissa of another value:
/// they lie within `±i32::MAX`).
const NEG_ZERO: i32 = i32::MIN;

/// `m / 10^decimals` (an exact integer over an exact power of ten: one
/// correctly rounded division).
#[inline]
fn decode(m: i32, decimals: u32) -> f64 {
    if m == NEG_ZERO {
        -0.0
    } else {
        f64::from(m) / POW10[decimals as usize]
    }
}

/// The mantissa of `v` at `decimals`, if decoding it gives `v`'s bits.
fn encode(v: f64, decimals: u32) -> Option<i32> {
    if v == 0.0 && v.is_sign_negative() {
        return Some(NEG_ZERO);
    }
    let x = v * POW10[decimals as usize];
    if x.is_nan() || x.abs() >= i32::MAX as f64 {
        return None;
    }
    // Rounded half away from zero; a wrong guess only fails the check.
    let m = (x + 0.5f64.copysign(x)) as i32;
    (decode(m, decimals).to_bits() == v.to_bits()).then_some(m)
}

fn encode3(v: [f64; 3], decimals: u32) -> Option<[i32; 3]> {
    Some([
        encode(v[0], decimals)?,
        encode(v[1], decimals)?,
        encode(v[2], decimals)?,
    ])
}

fn largest_mantissa(m: [i32; 3]) -> u32 {
    m.iter()
        .filter(|&&x| x != NEG_ZERO)
        .map(|x| x.unsigned_abs())
        .max()
        .unwrap_or(0)
}

/// Rows of three `f64` (the magnetometer, in the file's unit), each given
/// back with the bits it was pushed with.
///
/// A logger prints a fixed number of decimals (raw counts none), and the
/// value a correct parser reads from `d` decimals of text is the correctly
/// rounded `m / 10^d`, which is what one `f64` division of the integer `m`
/// by `10^d` gives. So the rows are held as `i32` mantissas at the fewest
/// decimals (up to 9) that give every value back, checked value by value:
/// 12 B a row instead of 24 (the idea behind ALP, Afroozeh et al., SIGMOD
/// 2024). A value that no such mantissa gives back (more digits, a
/// magnitude past `2^31 / 10^d`) turns the column into plain `f64` rows.
///
/// ```
/// let mut c = logio::Vec3Column::default();
/// c.push([0.1234567, -0.5, 0.0]);
/// c.push([20.0, -0.0, 1e-7]);
/// assert_eq!(c.get(0), [0.1234567, -0.5, 0.0]);
/// assert_eq!(c.get(1)[1].to_bits(), (-0.0f64).to_bits());
/// assert_eq!(c.bytes_per_row(), 12);
/// c.push([0.1 + 0.2, 0.0, 0.0]); // 0.30000000000000004: no decimal mantissa
/// assert_eq!((c.bytes_per_row(), c.get(2)[0]), (24, 0.1 + 0.2));
/// assert_eq!(c.get(0), [0.1234567, -0.5, 0.0]);
/// ```
#[derive(Debug, Clone)]
pub struct Vec3Column(Repr3);

#[derive(Debug, Clone)]
enum Repr3 {
    /// Each value is `m / 10^decimals`.
    Decimal {
        decimals: u32,
        /// The largest |m| held (bounds a change to more decimals).
        largest: u32,
        rows: Vec<[i32; 3]>,
    },
    Plain(Vec<[f64; 3]>),
}

impl Default for Vec3Column {
    fn default() -> Vec3Column {
        Vec3Column(Repr3::Decimal {
            decimals: 0,
            largest: 0,
            rows: Vec::new(),
        })
    }
}

impl Vec3Column {
    /// Appends a row.
    pub fn push(&mut self, v: [f64; 3]) {
        let (decimals, largest, rows) = match &mut self.0 {
            Repr3::Plain(rows) => return rows.push(v),
            Repr3::Decimal {
                decimals,
                largest,
                rows,
            } => (decimals, largest, rows),
        };
        if let Some(m) = encode3(v, *decimals) {
            *largest = (*largest).max(largest_mantissa(m));
            rows.push(m);
            return;
        }
        // More decimals, if the rows held so far still fit.
        for d in *decimals + 1..=MAX_DECIMALS {
            let grow = 10u64.pow(d - *decimals);
            if u64::from(*largest) * grow > i32::MAX as u64 {
                break;
            }
            if let Some(m) = encode3(v, d) {
                // m / 10^k and (m 10^j) / 10^(k + j) are the same rational
                // number, so the same correctly rounded f64.
                let grow = grow as i32;
                rows.iter_mut().flatten().for_each(|x| {
                    if *x != NEG_ZERO {
                        *x *= grow;
                    }
                });
                *largest = (*largest * grow as u32).max(largest_mantissa(m));
                *decimals = d;
                rows.push(m);
                return;
            }
        }
        let mut plain = Vec::with_capacity(rows.capacity().max(rows.len() + 1));
        plain.extend(rows.iter().map(|m| m.map(|x| decode(x, *decimals))));
        plain.push(v);
        self.0 = Repr3::Plain(plain);
    }

    /// Row `row`'s values, with the bits they were pushed with.
    #[inline]
    pub fn get(&self, row: usize) -> [f64; 3] {
        match &self.0 {
            Repr3::Decimal { decimals, rows, .. } => rows[row].map(|m| decode(m, *decimals)),
            Repr3::Plain(rows) => rows[row],
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        match &self.0 {
            Repr3::Decimal { rows, .. } => rows.len(),
            Repr3::Plain(rows) => rows.len(),
        }
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The rows in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = [f64; 3]> + '_ {
        (0..self.len()).map(|r| self.get(r))
    }

    /// The rows as plain `f64`.
    pub fn to_vec(&self) -> Vec<[f64; 3]> {
        self.iter().collect()
    }

    /// Bytes a row: 12 as decimal mantissas, 24 as plain `f64`.
    pub fn bytes_per_row(&self) -> usize {
        match &self.0 {
            Repr3::Decimal { .. } => 12,
            Repr3::Plain(_) => 24,
        }
    }

    /// Room for `extra` more rows.
    pub fn reserve(&mut self, extra: usize) {
        match &mut self.0 {
            Repr3::Decimal { rows, .. } => rows.reserve(extra),
            Repr3::Plain(rows) => rows.reserve(extra),
        }
    }

    /// Frees the room reserved beyond the rows.
    pub fn shrink_to_fit(&mut self) {
        match &mut self.0 {
            Repr3::Decimal { rows, .. } => rows.shrink_to_fit(),
            Repr3::Plain(rows) => rows.shrink_to_fit(),
        }
    }

    /// Heap bytes held (the capacity).
    pub fn heap_bytes(&self) -> usize {
        match &self.0 {
            Repr3::Decimal { rows, .. } => rows.capacity() * 12,
            Repr3::Plain(rows) => rows.capacity() * 24,
        }
    }
}

impl From<Vec<[f64; 3]>> for Vec3Column {
    fn from(rows: Vec<[f64; 3]>) -> Vec3Column {
        rows.into_iter().collect()
    }
}

impl FromIterator<[f64; 3]> for Vec3Column {
    fn from_iter<I: IntoIterator<Item = [f64; 3]>>(rows: I) -> Vec3Column {
        let mut c = Vec3Column::default();
        for v in rows {
            c.push(v);
        }
        c.shrink_to_fit();
        c
    }
}

/// One `f32` a row, NaN where the row has none: GPS speed or course, which
/// a log gives on its fix rows only. Held as the rows that have a value
/// while they are at most half the rows (8 B each instead of 4 B a row),
/// else as one value a row.
///
/// ```
/// let mut c = logio::SparseColumn::default();
/// for row in 0..10 {
///     c.push(if row % 5 == 0 { row as f32 } else { f32::NAN });
/// }
/// assert!(c.get(5) == 5.0 && c.get(6).is_nan() && c.len() == 10);
/// let present: Vec<(usize, f32)> = c.present().collect();
/// assert_eq!(present, [(0, 0.0), (5, 5.0)]);
/// let mut cursor = c.cursor();
/// assert!(cursor.at(4).is_nan() && cursor.at(5) == 5.0);
/// ```
#[derive(Debug, Clone)]
pub struct SparseColumn(ReprF);

#[derive(Debug, Clone)]
enum ReprF {
    Sparse {
        len: usize,
        rows: Vec<u32>,
        values: Vec<f32>,
    },
    Dense(Vec<f32>),
}

impl Default for SparseColumn {
    fn default() -> SparseColumn {
        SparseColumn(ReprF::Sparse {
            len: 0,
            rows: Vec::new(),
            values: Vec::new(),
        })
    }
}

/// A sparse column turns dense while it is read once this many rows show
/// more than half of them holding a value.
const SPARSE_JUDGED_AFTER_ROWS: usize = 1024;

impl SparseColumn {
    /// Appends a row's value (NaN: none).
    pub fn push(&mut self, v: f32) {
        match &mut self.0 {
            ReprF::Dense(d) => d.push(v),
            ReprF::Sparse { len, rows, values } => {
                if !v.is_nan() {
                    let row = u32::try_from(*len).expect("the log's rows are counted in u32");
                    rows.push(row);
                    values.push(v);
                }
                *len += 1;
                if *len >= SPARSE_JUDGED_AFTER_ROWS && 2 * rows.len() > *len {
                    let dense = self.dense();
                    self.0 = ReprF::Dense(dense);
                }
            }
        }
    }

    fn dense(&self) -> Vec<f32> {
        let mut d = Vec::with_capacity(self.len());
        let mut c = self.cursor();
        d.extend((0..self.len()).map(|r| c.at(r)));
        d
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        match &self.0 {
            ReprF::Sparse { len, .. } => *len,
            ReprF::Dense(d) => d.len(),
        }
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row `row`'s value, NaN where none (a binary search when sparse: use
    /// [`SparseColumn::cursor`] for rows in order).
    pub fn get(&self, row: usize) -> f32 {
        match &self.0 {
            ReprF::Dense(d) => d[row],
            ReprF::Sparse { rows, values, .. } => {
                assert!(row < self.len(), "row {row} of {}", self.len());
                match rows.binary_search(&(row as u32)) {
                    Ok(k) => values[k],
                    Err(_) => f32::NAN,
                }
            }
        }
    }

    /// A cursor for rows in increasing order: O(1) a row.
    pub fn cursor(&self) -> SparseCursor<'_> {
        SparseCursor { column: self, k: 0 }
    }

    /// The rows that hold a value (not NaN) and their values, in order.
    pub fn present(&self) -> impl Iterator<Item = (usize, f32)> + '_ {
        let (sparse, dense): (Option<_>, Option<_>) = match &self.0 {
            ReprF::Sparse { rows, values, .. } => (
                Some(rows.iter().zip(values).map(|(&r, &v)| (r as usize, v))),
                None,
            ),
            ReprF::Dense(d) => (
                None,
                Some(
                    d.iter()
                        .enumerate()
                        .filter(|(_, v)| !v.is_nan())
                        .map(|(r, &v)| (r, v)),
                ),
            ),
        };
        sparse
            .into_iter()
            .flatten()
            .chain(dense.into_iter().flatten())
    }

    /// The values a row, NaN where none.
    pub fn to_vec(&self) -> Vec<f32> {
        self.dense()
    }

    /// Frees the room beyond the rows, in the smaller of the two forms.
    pub fn shrink_to_fit(&mut self) {
        let (len, present) = (self.len(), self.present().count());
        let sparse = 2 * present <= len;
        match (&self.0, sparse) {
            (ReprF::Dense(_), true) => {
                let (rows, values) = self.present().map(|(r, v)| (r as u32, v)).unzip();
                self.0 = ReprF::Sparse { len, rows, values };
            }
            (ReprF::Sparse { .. }, false) => self.0 = ReprF::Dense(self.dense()),
            _ => {}
        }
        match &mut self.0 {
            ReprF::Sparse { rows, values, .. } => {
                rows.shrink_to_fit();
                values.shrink_to_fit();
            }
            ReprF::Dense(d) => d.shrink_to_fit(),
        }
    }

    /// Heap bytes held (the capacity).
    pub fn heap_bytes(&self) -> usize {
        match &self.0 {
            ReprF::Sparse { rows, values, .. } => rows.capacity() * 4 + values.capacity() * 4,
            ReprF::Dense(d) => d.capacity() * 4,
        }
    }
}

impl FromIterator<f32> for SparseColumn {
    fn from_iter<I: IntoIterator<Item = f32>>(values: I) -> SparseColumn {
        let mut c = SparseColumn::default();
        for v in values {
            c.push(v);
        }
        c.shrink_to_fit();
        c
    }
}

/// A forward cursor over a [`SparseColumn`].
#[derive(Debug, Clone)]
pub struct SparseCursor<'a> {
    column: &'a SparseColumn,
    k: usize,
}

impl SparseCursor<'_> {
    /// Row `row`'s value, NaN where none; rows must not go backwards.
    #[inline]
    pub fn at(&mut self, row: usize) -> f32 {
        match &self.column.0 {
            ReprF::Dense(d) => d[row],
            ReprF::Sparse { rows, values, .. } => {
                while self.k < rows.len() && (rows[self.k] as usize) < row {
                    self.k += 1;
                }
                match rows.get(self.k) {
                    Some(&r) if r as usize == row => values[self.k],
                    _ => f32::NAN,
                }
            }
        }
    }
}

/// One `u16` a row (a section label's index), held as runs of equal values:
/// 6 B a run.
///
/// ```
/// let c: logio::RunColumn = [0u16, 0, 1, 1, 1, 0].into_iter().collect();
/// assert_eq!((c.len(), c.runs(), c.get(3), c.get(5)), (6, 3, 1, 0));
/// let mut cursor = c.cursor();
/// assert_eq!((0..6).map(|r| cursor.at(r)).collect::<Vec<_>>(), [0, 0, 1, 1, 1, 0]);
/// ```
#[derive(Debug, Clone, Default)]
pub struct RunColumn {
    len: usize,
    /// First row of each run.
    starts: Vec<u32>,
    values: Vec<u16>,
}

impl RunColumn {
    /// Appends a row's value.
    pub fn push(&mut self, v: u16) {
        if self.values.last() != Some(&v) {
            let row = u32::try_from(self.len).expect("the log's rows are counted in u32");
            self.starts.push(row);
            self.values.push(v);
        }
        self.len += 1;
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of runs.
    pub fn runs(&self) -> usize {
        self.values.len()
    }

    /// Row `row`'s value (a binary search: use [`RunColumn::cursor`] for
    /// rows in order).
    pub fn get(&self, row: usize) -> u16 {
        assert!(row < self.len, "row {row} of {}", self.len);
        self.values[self.starts.partition_point(|&s| s as usize <= row) - 1]
    }

    /// A cursor for rows in increasing order: O(1) a row.
    pub fn cursor(&self) -> RunCursor<'_> {
        RunCursor { column: self, k: 0 }
    }

    /// Frees the room beyond the runs.
    pub fn shrink_to_fit(&mut self) {
        self.starts.shrink_to_fit();
        self.values.shrink_to_fit();
    }

    /// Heap bytes held (the capacity).
    pub fn heap_bytes(&self) -> usize {
        self.starts.capacity() * 4 + self.values.capacity() * 2
    }
}

impl FromIterator<u16> for RunColumn {
    fn from_iter<I: IntoIterator<Item = u16>>(values: I) -> RunColumn {
        let mut c = RunColumn::default();
        for v in values {
            c.push(v);
        }
        c.shrink_to_fit();
        c
    }
}

/// A forward cursor over a [`RunColumn`].
#[derive(Debug, Clone)]
pub struct RunCursor<'a> {
    column: &'a RunColumn,
    k: usize,
}

impl RunCursor<'_> {
    /// Row `row`'s value; rows must not go backwards.
    #[inline]
    pub fn at(&mut self, row: usize) -> u16 {
        let starts = &self.column.starts;
        while self.k + 1 < starts.len() && starts[self.k + 1] as usize <= row {
            self.k += 1;
        }
        self.column.values[self.k]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_grow_and_give_every_value_back() {
        let values = [
            [1.0, -2.0, 3.0],
            [0.5, 0.25, -0.125],
            [0.1234567, -0.0000001, 0.9999999],
            [-0.0, 0.0, 2.147],
        ];
        let mut c = Vec3Column::default();
        for v in values {
            c.push(v);
        }
        assert_eq!(c.bytes_per_row(), 12);
        for (r, v) in values.iter().enumerate() {
            assert_eq!(c.get(r).map(f64::to_bits), v.map(f64::to_bits), "row {r}");
        }
    }

    #[test]
    fn values_without_a_mantissa_turn_the_column_plain() {
        for odd in [1e-10, 3.0e9, f64::MIN_POSITIVE, 1.0 / 3.0] {
            let mut c = Vec3Column::default();
            c.push([0.1, 0.2, 0.3]);
            c.push([odd, 0.0, 0.0]);
            assert_eq!(c.bytes_per_row(), 24, "{odd}");
            assert_eq!(c.get(0), [0.1, 0.2, 0.3]);
            assert_eq!(c.get(1)[0].to_bits(), odd.to_bits());
        }
        // Too many decimals for the magnitudes already held.
        let mut c = Vec3Column::default();
        c.push([123_456.0, 0.0, 0.0]);
        c.push([0.000001, 0.0, 0.0]);
        assert_eq!(
            (c.bytes_per_row(), c.get(0)[0], c.get(1)[0]),
            (24, 123_456.0, 0.000001)
        );
    }

    proptest::proptest! {
        /// Any printed decimals, any finite value: the bits come back.
        #[test]
        fn the_bits_come_back(
            rows in proptest::collection::vec(
                (
                    proptest::num::f64::POSITIVE
                        | proptest::num::f64::NEGATIVE
                        | proptest::num::f64::NORMAL
                        | proptest::num::f64::SUBNORMAL
                        | proptest::num::f64::ZERO,
                    -3.0f64..3.0,
                    0usize..10,
                ),
                1..60,
            )
        ) {
            let mut c = Vec3Column::default();
            let mut want = Vec::new();
            for (raw, printed, decimals) in rows {
                // A value as a logger prints it, and one of any bits.
                let text = format!("{printed:.decimals$}");
                let v = [text.parse::<f64>().unwrap(), raw, -text.parse::<f64>().unwrap()];
                c.push(v);
                want.push(v);
            }
            for (r, v) in want.iter().enumerate() {
                proptest::prop_assert_eq!(c.get(r).map(f64::to_bits), v.map(f64::to_bits));
            }
        }

        /// Printed decimals only: the column stays at 12 B a row.
        #[test]
        fn printed_decimals_stay_compact(
            rows in proptest::collection::vec((-2.0f64..2.0, 0usize..8), 1..60)
        ) {
            let mut c = Vec3Column::default();
            let mut want = Vec::new();
            for (printed, decimals) in rows {
                let v: f64 = format!("{printed:.decimals$}").parse().unwrap();
                c.push([v, -v, 0.5 * v]);
                want.push([v, -v, 0.5 * v]);
            }
            for (r, v) in want.iter().enumerate() {
                proptest::prop_assert_eq!(c.get(r).map(f64::to_bits), v.map(f64::to_bits));
            }
            proptest::prop_assert_eq!(c.bytes_per_row(), 12);
        }

        /// Sparse or dense, the same values; the smaller form is kept.
        #[test]
        fn sparse_column_gives_the_values_back(
            values in proptest::collection::vec(proptest::option::weighted(0.3, -100.0f32..100.0), 0..3000)
        ) {
            let values: Vec<f32> = values.into_iter().map(|v| v.unwrap_or(f32::NAN)).collect();
            let c: SparseColumn = values.iter().copied().collect();
            let mut cursor = c.cursor();
            for (r, v) in values.iter().enumerate() {
                proptest::prop_assert_eq!(c.get(r).to_bits(), v.to_bits());
                proptest::prop_assert_eq!(cursor.at(r).to_bits(), v.to_bits());
            }
            let present = values.iter().filter(|v| !v.is_nan()).count();
            proptest::prop_assert_eq!(c.present().count(), present);
            proptest::prop_assert!(c.heap_bytes() <= 4 * values.len().max(1) + 16);
        }
    }

    #[test]
    fn a_dense_column_turns_dense_while_it_is_read() {
        let mut c = SparseColumn::default();
        for r in 0..100_000 {
            c.push(r as f32);
        }
        assert!(c.heap_bytes() < 100_000 * 6);
        assert_eq!(c.get(99_999), 99_999.0);
    }

    #[test]
    fn runs_give_the_values_back() {
        let values: Vec<u16> = (0..1000).map(|r| ((r / 7) % 3) as u16).collect();
        let c: RunColumn = values.iter().copied().collect();
        let mut cursor = c.cursor();
        for (r, &v) in values.iter().enumerate() {
            assert_eq!((c.get(r), cursor.at(r)), (v, v));
        }
        assert_eq!(c.runs(), 1000usize.div_ceil(7));
    }
}
