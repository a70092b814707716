//! Reading text files that may not be text: geolab's readers stream their input and
//! stop at the first sign that it is not a text file of lines (a NUL byte, or a line
//! longer than [`MAX_LINE_BYTES`]), naming the line, instead of reading `/dev/zero` or a
//! binary file into memory. A line ends at `\n`, `\r\n` or a lone `\r` (old Mac files).

use std::io::{BufRead, BufReader, ErrorKind, Read};

/// The longest line accepted, in bytes (an OBJ or CSV line is far shorter).
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// Why the input is not a text file of lines, and where.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct NotText {
    /// The 1-based line.
    pub line: usize,
    /// What was found.
    pub reason: String,
}

impl NotText {
    /// The `NotText` inside an I/O error from a [`TextGuard`], if that is what it is.
    pub fn of(error: &std::io::Error) -> Option<&NotText> {
        error.get_ref().and_then(|e| e.downcast_ref::<NotText>())
    }
}

/// A reader that passes bytes through until it meets a NUL byte or a line longer than
/// [`MAX_LINE_BYTES`]; then it fails with an [`ErrorKind::InvalidData`] error holding a
/// [`NotText`]. It counts lines the way [`Lines`] does.
#[derive(Debug)]
pub struct TextGuard<R> {
    inner: R,
    line: usize,
    line_bytes: usize,
    after_cr: bool,
    /// The problem found in the last read, reported by the next one (the bytes before
    /// it are delivered first, so that earlier lines are read and judged first).
    pending: Option<NotText>,
}

impl<R: Read> TextGuard<R> {
    /// Guards `inner`.
    pub fn new(inner: R) -> Self {
        Self {
            inner,
            line: 1,
            line_bytes: 0,
            after_cr: false,
            pending: None,
        }
    }
}

impl<R: Read> Read for TextGuard<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if let Some(not_text) = self.pending.take() {
            return Err(std::io::Error::new(ErrorKind::InvalidData, not_text));
        }
        loop {
            let n = self.inner.read(buf)?;
            if n == 0 {
                return Ok(0);
            }
            // Every line end is handed on as one \n: a lone \r and the \r of a \r\n
            // become \n and the \n after a \r is dropped, whichever read it comes in
            // (a \r that ends one read and the \n that starts the next are one line
            // end), so that readers that count lines by \n (the csv crate, TOML's
            // spans) count the same lines.
            let mut out = 0;
            for i in 0..n {
                let b = buf[i];
                let reason = match b {
                    0 => Some(
                        "a NUL byte: this is binary data, not a text file (OBJ and CSV files are text)"
                            .to_owned(),
                    ),
                    b'\n' if self.after_cr => {
                        // The \n of a \r\n: the line already ended.
                        self.after_cr = false;
                        continue;
                    }
                    b'\n' | b'\r' => {
                        self.line += 1;
                        self.line_bytes = 0;
                        self.after_cr = b == b'\r';
                        buf[out] = b'\n';
                        out += 1;
                        continue;
                    }
                    _ => {
                        self.after_cr = false;
                        self.line_bytes += 1;
                        (self.line_bytes > MAX_LINE_BYTES).then(|| {
                            format!(
                                "longer than {MAX_LINE_BYTES} bytes: this is not a text file of lines (OBJ and CSV lines are far shorter)"
                            )
                        })
                    }
                };
                if let Some(reason) = reason {
                    let not_text = NotText {
                        line: self.line,
                        reason,
                    };
                    if out == 0 {
                        return Err(std::io::Error::new(ErrorKind::InvalidData, not_text));
                    }
                    self.pending = Some(not_text);
                    return Ok(out);
                }
                buf[out] = b;
                out += 1;
            }
            // A read of nothing but the \n of a \r\n hands on nothing: read on (0
            // would say the input ended).
            if out > 0 {
                return Ok(out);
            }
        }
    }
}

/// The lines of a guarded input, one at a time (no line is ever longer than
/// [`MAX_LINE_BYTES`] in memory).
#[derive(Debug)]
pub struct Lines<R> {
    reader: BufReader<TextGuard<R>>,
    line: Vec<u8>,
    number: usize,
    after_cr: bool,
    done: bool,
}

impl<R: Read> Lines<R> {
    /// The lines of `inner`.
    pub fn new(inner: R) -> Self {
        Self {
            reader: BufReader::with_capacity(1 << 16, TextGuard::new(inner)),
            line: Vec::new(),
            number: 0,
            after_cr: false,
            done: false,
        }
    }

    /// The next line (1-based number, bytes without the line end), or None at the end.
    pub fn next_line(&mut self) -> std::io::Result<Option<(usize, &[u8])>> {
        if self.done {
            return Ok(None);
        }
        self.line.clear();
        loop {
            let buf = match self.reader.fill_buf() {
                Ok(buf) => buf,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if buf.is_empty() {
                self.done = true;
                if self.line.is_empty() && self.number > 0 && !self.pending_text() {
                    return Ok(None);
                }
                self.number += 1;
                return Ok(Some((self.number, &self.line)));
            }
            let mut used = 0;
            let mut ended = false;
            for &b in buf {
                used += 1;
                match b {
                    b'\n' if self.after_cr => self.after_cr = false,
                    b'\n' | b'\r' => {
                        self.after_cr = b == b'\r';
                        ended = true;
                        break;
                    }
                    _ => {
                        self.after_cr = false;
                        self.line.push(b);
                    }
                }
            }
            self.reader.consume(used);
            if ended {
                self.number += 1;
                return Ok(Some((self.number, &self.line)));
            }
        }
    }

    /// Whether the input ended with text after the last line end (a last line without
    /// a line end); an input that ends right after a line end has no such line.
    fn pending_text(&self) -> bool {
        !self.line.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(text: &[u8]) -> Result<Vec<(usize, String)>, std::io::Error> {
        let mut l = Lines::new(text);
        let mut out = Vec::new();
        while let Some((n, line)) = l.next_line()? {
            out.push((n, String::from_utf8_lossy(line).into_owned()));
        }
        Ok(out)
    }

    /// A reader that hands on one byte at a time: every \r sits at a read's end.
    struct OneByte<'a>(&'a [u8]);
    impl Read for OneByte<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            match self.0.split_first() {
                Some((b, rest)) if !buf.is_empty() => {
                    buf[0] = *b;
                    self.0 = rest;
                    Ok(1)
                }
                _ => Ok(0),
            }
        }
    }

    /// Whatever the reads' boundaries, the guard hands on each line end as one \n: a
    /// lone \r at the end of a read (it was left as \r, and a reader counting \n saw
    /// a wrong line), and a \r\n split across two reads.
    #[test]
    fn line_ends_are_one_newline_across_read_boundaries() {
        for text in [&b"a\rb\r\nc\nd\r"[..], b"\r\r\n\n\r", b"x = 1\ry = 2\r"] {
            let mut whole = String::new();
            TextGuard::new(text).read_to_string(&mut whole).unwrap();
            let mut split = String::new();
            TextGuard::new(OneByte(text))
                .read_to_string(&mut split)
                .unwrap();
            assert_eq!(whole, split, "{text:?}");
            assert!(!whole.contains('\r'), "{whole:?}");
            let ends = text.iter().filter(|b| **b == b'\r').count()
                + text
                    .windows(2)
                    .filter(|w| w[1] == b'\n' && w[0] != b'\r')
                    .count()
                + usize::from(text.first() == Some(&b'\n'));
            assert_eq!(whole.matches('\n').count(), ends, "{text:?}: {whole:?}");
        }
    }

    #[test]
    fn every_line_end_counts_once() {
        let want: Vec<(usize, String)> = vec![(1, "a".into()), (2, "b".into()), (3, "c".into())];
        assert_eq!(lines(b"a\nb\nc\n").unwrap(), want);
        assert_eq!(lines(b"a\r\nb\r\nc").unwrap(), want);
        assert_eq!(lines(b"a\rb\rc\r").unwrap(), want);
        assert_eq!(lines(b"a\rb\r\nc").unwrap(), want);
        assert_eq!(lines(b"").unwrap(), vec![(1, String::new())]);
        assert_eq!(
            lines(b"a\n\nb").unwrap(),
            vec![(1, "a".into()), (2, String::new()), (3, "b".into())]
        );
    }

    #[test]
    fn binary_input_stops_at_its_first_bad_line() {
        let e = lines(b"v 0 0 0\r\nv 1 \x00 0\n").unwrap_err();
        let not_text = NotText::of(&e).unwrap();
        assert_eq!(not_text.line, 2);
        assert!(not_text.reason.contains("NUL"), "{not_text}");
        // An endless line is refused once it passes the cap, not read to the end.
        let endless = std::io::repeat(b'7').take(3 * MAX_LINE_BYTES as u64);
        let mut l = Lines::new(endless);
        let e = l.next_line().unwrap_err();
        assert_eq!(NotText::of(&e).unwrap().line, 1);
        // The guard alone, as the CSV reader uses it: the same line numbers.
        let mut guarded = TextGuard::new(&b"x,y,z\r1,2,3\r4,\x005,6"[..]);
        let mut sink = Vec::new();
        let e = guarded.read_to_end(&mut sink).unwrap_err();
        assert_eq!(NotText::of(&e).unwrap().line, 3);
    }
}
