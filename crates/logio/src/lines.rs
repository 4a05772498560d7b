//! Line numbers of records. The csv crate's own `Position::line` does not
//! count skipped blank lines and is off by one after CRLF line ends, so the
//! input (`\r\n`, `\n` or `\r` line ends) is passed through [`LineCounter`], which notes every run of `\r`/`\n`
//! bytes; a record's line is then found from the byte offset csv reports.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::io::{self, Read};
use std::rc::Rc;

/// A run of line-end bytes: `[start, end)` and the `\n` it holds.
#[derive(Debug, Clone, Copy)]
struct Run {
    start: u64,
    end: u64,
    /// Line ends in the run: `\r\n`, a lone `\n` or a lone `\r` count one each.
    newlines: u64,
    last_cr: bool,
}

#[derive(Debug, Default)]
struct State {
    /// Closed runs not yet passed by a query.
    runs: VecDeque<Run>,
    /// The run still open at the end of the bytes read so far.
    open: Option<Run>,
    /// Bytes read so far.
    offset: u64,
    /// `\n` in runs already passed.
    passed_newlines: u64,
}

/// Shared view of the line ends a [`LineCounter`] has seen. Query it for
/// every record: a query releases the line ends before that record, so the
/// memory held is bounded by the csv reader's read-ahead.
#[derive(Debug, Clone, Default)]
pub(crate) struct LineIndex(Rc<RefCell<State>>);

/// Passes bytes through, noting line ends for [`LineIndex`].
pub(crate) struct LineCounter<R> {
    inner: R,
    index: LineIndex,
}

impl<R: Read> LineCounter<R> {
    pub fn new(inner: R) -> (LineCounter<R>, LineIndex) {
        let index = LineIndex::default();
        (
            LineCounter {
                inner,
                index: index.clone(),
            },
            index,
        )
    }
}

impl<R: Read> Read for LineCounter<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        let mut s = self.index.0.borrow_mut();
        let base = s.offset;
        let bytes = &buf[..n];
        // The bytes between two line ends close the run open before them.
        let mut after = 0;
        for i in memchr::memchr2_iter(b'\n', b'\r', bytes) {
            if i > after {
                if let Some(run) = s.open.take() {
                    s.runs.push_back(run);
                }
            }
            after = i + 1;
            let (at, b) = (base + i as u64, bytes[i]);
            let run = s.open.get_or_insert(Run {
                start: at,
                end: at,
                newlines: 0,
                last_cr: false,
            });
            run.end = at + 1;
            if b == b'\r' || !run.last_cr {
                run.newlines += 1;
            }
            run.last_cr = b == b'\r';
        }
        if n > after {
            if let Some(run) = s.open.take() {
                s.runs.push_back(run);
            }
        }
        s.offset = base + n as u64;
        if n == 0 {
            if let Some(run) = s.open.take() {
                s.runs.push_back(run);
            }
        }
        Ok(n)
    }
}

impl LineIndex {
    /// The 1-based line of the record csv reports at byte offset `byte`
    /// (csv reports the offset just after the previous record's first
    /// line-end byte, before any blank lines). Queries must not go backwards.
    pub fn line_of_record(&self, byte: u64) -> u64 {
        let mut s = self.0.borrow_mut();
        while let Some(run) = s.runs.front().copied() {
            if run.end <= byte {
                s.passed_newlines += run.newlines;
                s.runs.pop_front();
            } else if run.start <= byte {
                // The record starts after this run of line ends.
                s.passed_newlines += run.newlines;
                s.runs.pop_front();
                break;
            } else {
                break;
            }
        }
        s.passed_newlines + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hands out two bytes a read, so that runs cross read boundaries.
    struct Trickle<'a>(&'a [u8]);

    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            let n = self.0.len().min(2).min(buf.len());
            buf[..n].copy_from_slice(&self.0[..n]);
            self.0 = &self.0[n..];
            Ok(n)
        }
    }

    fn lines(text: &str) -> Vec<u64> {
        let (counter, index) = LineCounter::new(Trickle(text.as_bytes()));
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(counter);
        let mut record = csv::ByteRecord::new();
        let mut out = Vec::new();
        while reader.read_byte_record(&mut record).unwrap() {
            out.push(index.line_of_record(record.position().unwrap().byte()));
        }
        out
    }

    #[test]
    fn blank_lines_crlf_and_quoted_newlines_are_counted() {
        assert_eq!(lines("h\na\n\nb\n"), [1, 2, 4]);
        assert_eq!(lines("h\r\na\r\n\r\nb\r\n"), [1, 2, 4]);
        assert_eq!(lines("\n\nh\n\"a\r\n\nx\"\r\nb\n"), [3, 4, 7]);
        assert_eq!(lines("\u{feff}h\r\na\r\n\r\n\r\nb\r\n\n\nc"), [1, 2, 5, 8]);
        assert_eq!(lines("h\ra\rb"), [1, 2, 3]);
    }

    proptest::proptest! {
        /// Against a plain count: any mix of line ends, blank lines and
        /// quoted fields holding line ends.
        #[test]
        fn lines_match_a_plain_count(
            records in proptest::collection::vec(
                (0usize..3, 0usize..3, proptest::bool::ANY, 0usize..3),
                1..40,
            )
        ) {
            const ENDS: [&str; 3] = ["\n", "\r\n", "\r"];
            let mut text = String::new();
            let mut expected = Vec::new();
            let mut line = 1u64;
            for (end, blanks, quoted, inner) in records {
                expected.push(line);
                text.push_str("a,");
                if quoted {
                    text.push('"');
                    for _ in 0..inner {
                        text.push('x');
                        text.push_str(ENDS[end]);
                        line += 1;
                    }
                    text.push('"');
                } else {
                    text.push('b');
                }
                for _ in 0..=blanks {
                    text.push_str(ENDS[end]);
                    line += 1;
                }
            }
            proptest::prop_assert_eq!(lines(&text), expected);
        }
    }
}
