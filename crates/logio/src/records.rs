//! The input's records read again for the calibrated log: split as the csv
//! crate splits them, but a line that csv would give back unchanged (no
//! quote, no carriage return but a final one) is handed over whole, so the
//! second pass copies bytes instead of parsing every cell again. From the
//! first line that is not such a line on, csv reads the rest.

use std::io::{self, Cursor, Read};

use csv::ByteRecord;

use crate::lines::LineIndex;
use crate::reader::{csv_reader, record_line, CsvReader};

/// Bytes read from the input at a time.
const CHUNK: usize = 1 << 20;

/// One record of the input.
pub(crate) enum Record<'r> {
    /// A whole line without its line end: its fields are the pieces between
    /// commas, none of them holds a quote or a line end, and not all are
    /// empty.
    Line(&'r [u8]),
    /// The fields csv read.
    Fields(&'r ByteRecord),
}

impl Record<'_> {
    /// The number of fields.
    pub(crate) fn len(&self) -> usize {
        match self {
            // A loop the compiler vectorises: faster than memchr's search
            // on lines of a hundred bytes with a dozen commas.
            Record::Line(line) => 1 + line.iter().filter(|&&b| b == b',').count(),
            Record::Fields(r) => r.len(),
        }
    }
}

/// What [`Records::next_line`] found.
enum Next {
    /// A line for [`Record::Line`]: `buf[start..end]`.
    Line(usize, usize),
    /// A line that csv must read (left unread).
    Csv,
    /// The end of the input.
    End,
}

/// The records of an input, in order, blank lines skipped as csv skips them.
pub(crate) struct Records<'a> {
    state: State<'a>,
    record: ByteRecord,
}

enum State<'a> {
    Lines {
        input: Box<dyn Read + Send + 'a>,
        /// The unread bytes are `buf[start..end]`.
        buf: Vec<u8>,
        start: usize,
        end: usize,
        eof: bool,
        /// The line ends in `buf[..end]`, the next one at `ends[next]`.
        ends: Vec<usize>,
        next: usize,
        /// No quote or carriage return in `buf[..clean]`.
        clean: usize,
    },
    Csv {
        csv: CsvReader<'a>,
        lines: LineIndex,
    },
    /// Between the two: never seen by a caller.
    Switching,
}

impl<'a> Records<'a> {
    /// The records of `input`, from its first byte.
    pub(crate) fn new(input: Box<dyn Read + Send + 'a>) -> Records<'a> {
        Records {
            state: State::Lines {
                input,
                buf: vec![0; CHUNK],
                start: 0,
                end: 0,
                eof: false,
                ends: Vec::new(),
                next: 0,
                clean: 0,
            },
            record: ByteRecord::new(),
        }
    }

    /// The records that `csv` reads from where it is (past a header that
    /// needed csv).
    pub(crate) fn from_csv(csv: CsvReader<'a>, lines: LineIndex) -> Records<'a> {
        Records {
            state: State::Csv { csv, lines },
            record: ByteRecord::new(),
        }
    }

    /// The next record, None at the end of the input.
    pub(crate) fn next_record(&mut self) -> Result<Option<Record<'_>>, csv::Error> {
        if let State::Lines { .. } = self.state {
            match self.next_line()? {
                Next::Line(start, end) => {
                    let State::Lines { buf, .. } = &self.state else {
                        unreachable!("still reading lines")
                    };
                    return Ok(Some(Record::Line(&buf[start..end])));
                }
                Next::End => return Ok(None),
                Next::Csv => self.switch_to_csv(),
            }
        }
        let State::Csv { csv, lines } = &mut self.state else {
            unreachable!("reading through csv")
        };
        if !csv.read_byte_record(&mut self.record)? {
            return Ok(None);
        }
        // The line index is queried only to release the line ends it holds:
        // memory must not grow with the rows.
        record_line(lines, &self.record);
        Ok(Some(Record::Fields(&self.record)))
    }

    /// The next non-blank line, or where csv must read from.
    fn next_line(&mut self) -> Result<Next, io::Error> {
        let State::Lines {
            input,
            buf,
            start,
            end,
            eof,
            ends,
            next,
            clean,
        } = &mut self.state
        else {
            unreachable!("reading lines")
        };
        loop {
            let line_end = match ends.get(*next) {
                Some(&nl) => {
                    *next += 1;
                    nl
                }
                None if *eof => {
                    if *start == *end {
                        return Ok(Next::End);
                    }
                    *end
                }
                None => {
                    // Keep the unread bytes (no line end among them), then
                    // read more: the line ends and the first quote or
                    // carriage return of the whole buffer at once.
                    let kept_special = if *clean >= *start {
                        (*clean < *end).then(|| *clean - *start)
                    } else {
                        memchr::memchr2(b'"', b'\r', &buf[*start..*end])
                    };
                    buf.copy_within(*start..*end, 0);
                    let kept = *end - *start;
                    (*start, *end) = (0, kept);
                    if kept == buf.len() {
                        buf.resize(2 * buf.len(), 0);
                    }
                    let n = loop {
                        match input.read(&mut buf[kept..]) {
                            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                            other => break other?,
                        }
                    };
                    *end += n;
                    *eof = n == 0;
                    // Only the new bytes are searched for line ends: the kept
                    // ones hold none.
                    let fresh = &buf[kept..*end];
                    ends.clear();
                    ends.extend(memchr::memchr_iter(b'\n', fresh).map(|k| kept + k));
                    *next = 0;
                    *clean = kept_special
                        .unwrap_or_else(|| kept + memchr::memchr2(b'"', b'\r', fresh).unwrap_or(n));
                    continue;
                }
            };
            let line_start = *start;
            let mut stop = line_end;
            if stop > line_start && buf[stop - 1] == b'\r' {
                stop -= 1;
            }
            let line = &buf[line_start..stop];
            let plain = (stop <= *clean || memchr::memchr2(b'"', b'\r', line).is_none())
                && line.iter().any(|&b| b != b',');
            if !plain && !line.is_empty() {
                return Ok(Next::Csv);
            }
            *start = (line_end + 1).min(*end);
            if plain {
                return Ok(Next::Line(line_start, stop));
            }
            // A blank line: csv skips it.
        }
    }

    /// From the unread bytes on, csv reads the input.
    fn switch_to_csv(&mut self) {
        let State::Lines {
            input,
            buf,
            start,
            end,
            ..
        } = std::mem::replace(&mut self.state, State::Switching)
        else {
            unreachable!("switching from lines")
        };
        let rest = Cursor::new(buf[start..end].to_vec());
        let (csv, lines) = csv_reader(Box::new(rest.chain(input)));
        self.state = State::Csv { csv, lines };
    }
}

#[cfg(test)]
mod tests {
    use super::{Record, Records};
    use crate::reader::csv_reader;
    use proptest::prelude::*;

    /// Records as their fields.
    type Split = Vec<Vec<Vec<u8>>>;

    /// Every record as csv's fields, through `Records` and through csv alone.
    fn both(text: &[u8], chunk_reads: usize) -> (Split, Split) {
        let fields = |r: Record<'_>| -> Vec<Vec<u8>> {
            match r {
                Record::Line(line) => line.split(|&b| b == b',').map(<[u8]>::to_vec).collect(),
                Record::Fields(f) => f.iter().map(<[u8]>::to_vec).collect(),
            }
        };
        // A reader that gives a few bytes at a time, to cut lines anywhere.
        struct Dribble<'t>(&'t [u8], usize);
        impl std::io::Read for Dribble<'_> {
            fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
                let n = self.1.min(self.0.len()).min(out.len());
                out[..n].copy_from_slice(&self.0[..n]);
                self.0 = &self.0[n..];
                Ok(n)
            }
        }
        let mut ours = Vec::new();
        let mut r = Records::new(Box::new(Dribble(text, chunk_reads)));
        while let Some(rec) = r.next_record().unwrap() {
            ours.push(fields(rec));
        }
        let mut theirs = Vec::new();
        let (csv, lines) = csv_reader(Box::new(std::io::Cursor::new(text.to_vec())));
        let mut r = Records::from_csv(csv, lines);
        while let Some(rec) = r.next_record().unwrap() {
            theirs.push(fields(rec));
        }
        (ours, theirs)
    }

    #[test]
    fn lines_longer_than_the_buffer_split_as_csv_splits_them() {
        let long = "x".repeat(3 * super::CHUNK);
        for text in [
            format!("t,a\n1,{long}\n2,3\n"),
            format!("t,a\n1,{long}\"\n2,3\n"),
            format!("t,a\n\"{long}\",1\n2,3\n"),
        ] {
            let (ours, theirs) = both(text.as_bytes(), 1 << 16);
            assert_eq!(ours, theirs);
        }
    }

    #[test]
    fn lines_split_as_csv_splits_them() {
        for text in [
            &b"t,a\n1,2\n3,4\n"[..],
            b"t,a\r\n1,2\r\n\r\n3,4",
            b"t,a\n\n\n1,2\n,,\n,x\n",
            b"t,a\n1,\"2,5\"\n3,4\n",
            b"t,a\n1,2\r3,4\n5,6\n",
            b"t,a\n1,\"two\nlines\"\n7,8\n",
            b"",
            b"\n\n",
            b"only",
        ] {
            for chunk in [1, 3, 64] {
                let (ours, theirs) = both(text, chunk);
                assert_eq!(
                    ours,
                    theirs,
                    "{:?} read {chunk} at a time",
                    String::from_utf8_lossy(text)
                );
            }
        }
    }

    proptest! {
        #[test]
        fn any_text_splits_as_csv_splits_it(
            text in proptest::collection::vec(
                prop_oneof![Just(b'a'), Just(b','), Just(b'\n'), Just(b'\r'), Just(b'"'), Just(b' ')],
                0..200,
            ),
            chunk in 1usize..50,
        ) {
            let (ours, theirs) = both(&text, chunk);
            prop_assert_eq!(ours, theirs);
        }
    }
}
