//! The binary readers' input (DataFlash, ULog): a window on a byte stream,
//! read in large chunks and dropped once consumed, so that a record can be
//! looked at whole, and past, before it is taken.

use std::io::Read;

use super::SourceError;

/// A window on `input`.
pub(crate) struct Window<R> {
    input: R,
    /// How many bytes to read at least at a time.
    chunk: usize,
    data: Vec<u8>,
    start: usize,
    consumed: u64,
    eof: bool,
}

impl<R: Read> Window<R> {
    /// Over `input`, reading `chunk` bytes or more at a time.
    pub(crate) fn new(input: R, chunk: usize) -> Window<R> {
        Window {
            input,
            chunk,
            data: Vec::with_capacity(chunk),
            start: 0,
            consumed: 0,
            eof: false,
        }
    }

    /// All the bytes available (read, not consumed).
    pub(crate) fn bytes(&self) -> &[u8] {
        &self.data[self.start..]
    }

    pub(crate) fn available(&self) -> usize {
        self.data.len() - self.start
    }

    /// `n` bytes from `from` on (within what is available).
    pub(crate) fn at(&self, from: usize, n: usize) -> &[u8] {
        &self.data[self.start + from..self.start + from + n]
    }

    /// The file offset of the first unconsumed byte.
    pub(crate) fn offset(&self) -> u64 {
        self.consumed + self.start as u64
    }

    pub(crate) fn consume(&mut self, n: usize) {
        self.start += n.min(self.available());
    }

    /// Try to make `n` bytes available; returns how many are (`n` at most).
    /// `name` is the file's, for the error.
    pub(crate) fn fill(&mut self, n: usize, name: &str) -> Result<usize, SourceError> {
        while self.available() < n && !self.eof {
            if self.start > 0 {
                self.data.drain(..self.start);
                self.consumed += self.start as u64;
                self.start = 0;
            }
            let old = self.data.len();
            self.data.resize(old + self.chunk.max(n), 0);
            let got = loop {
                match self.input.read(&mut self.data[old..]) {
                    Ok(k) => break k,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(e) => return Err(SourceError::io(name, e)),
                }
            };
            self.data.truncate(old + got);
            self.eof = got == 0;
        }
        Ok(self.available().min(n))
    }

    /// Make `n` bytes available; false if the input ends first.
    pub(crate) fn fill_to(&mut self, n: usize, name: &str) -> Result<bool, SourceError> {
        Ok(self.fill(n, name)? == n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reader that gives one byte a call, and is interrupted in between.
    struct Trickle<'a>(&'a [u8], bool);

    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            self.1 = !self.1;
            if self.1 {
                return Err(std::io::ErrorKind::Interrupted.into());
            }
            let n = self.0.len().min(buf.len()).min(1);
            buf[..n].copy_from_slice(&self.0[..n]);
            self.0 = &self.0[n..];
            Ok(n)
        }
    }

    #[test]
    fn fills_across_chunks_and_counts_the_offset() {
        let data: Vec<u8> = (0..=255).collect();
        let mut w = Window::new(Trickle(&data, false), 4);
        assert_eq!(w.fill(10, "x").unwrap(), 10);
        assert_eq!(w.at(2, 3), [2, 3, 4]);
        w.consume(7);
        assert!(w.fill_to(20, "x").unwrap());
        assert_eq!((w.offset(), w.bytes()[0]), (7, 7));
        assert_eq!(w.fill(1000, "x").unwrap(), 249);
        w.consume(1000);
        assert_eq!(w.offset(), 256);
        assert_eq!(w.fill(3, "x").unwrap(), 0);
        assert!(!w.fill_to(1, "x").unwrap());
    }
}
