//! Buffered output of numbers, ASCII or little-endian binary.
//!
//! Writers push numbers into an [`Out`], which formats them into one reusable buffer and
//! hands full chunks to the underlying writer: no allocation per element. ASCII floats are
//! written with the shortest representation that reads back to the same `f64` (`ryu`), so
//! ASCII output is lossless and identical on every platform. Long runs of ASCII records
//! (nodes, elements) are formatted in parallel by chunks, each into its own buffer, and
//! written in order ([`Out::par_records`]): the same bytes for any number of threads.

use std::io::{self, Write};

/// Bytes gathered before a chunk is passed on.
const CHUNK: usize = 1 << 16;

/// Records a parallel task of [`Out::par_records`] formats at a time.
pub(crate) const RECORD_CHUNK: usize = 16_384;
/// Chunks [`Out::par_records`] formats before it writes them (bounds the memory held in
/// buffers).
pub(crate) const RECORD_WINDOW: usize = 16;

/// A chunked writer with number formatting.
pub(crate) struct Out<'w> {
    inner: &'w mut dyn Write,
    buf: Vec<u8>,
    ryu: ryu::Buffer,
    itoa: itoa::Buffer,
}

impl<'w> Out<'w> {
    /// Wraps `inner`.
    pub(crate) fn new(inner: &'w mut dyn Write) -> Self {
        Out {
            inner,
            buf: Vec::with_capacity(CHUNK + 256),
            ryu: ryu::Buffer::new(),
            itoa: itoa::Buffer::new(),
        }
    }

    #[inline]
    fn maybe_flush(&mut self) -> io::Result<()> {
        if self.buf.len() >= CHUNK {
            self.inner.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }

    /// Raw bytes.
    #[inline]
    pub(crate) fn bytes(&mut self, b: &[u8]) -> io::Result<()> {
        if b.len() > CHUNK {
            self.inner.write_all(&self.buf)?;
            self.buf.clear();
            self.inner.write_all(b)?;
            return Ok(());
        }
        self.buf.extend_from_slice(b);
        self.maybe_flush()
    }

    /// A string.
    #[inline]
    pub(crate) fn s(&mut self, s: &str) -> io::Result<()> {
        self.bytes(s.as_bytes())
    }

    /// One byte.
    #[inline]
    pub(crate) fn byte(&mut self, b: u8) -> io::Result<()> {
        self.buf.push(b);
        self.maybe_flush()
    }

    /// An integer in decimal.
    #[inline]
    pub(crate) fn int<I: itoa::Integer>(&mut self, i: I) -> io::Result<()> {
        let s = self.itoa.format(i);
        self.buf.extend_from_slice(s.as_bytes());
        self.maybe_flush()
    }

    /// A float, shortest round-trip form; integral values without a fraction (`2`, not `2.0`).
    #[inline]
    pub(crate) fn float(&mut self, x: f64) -> io::Result<()> {
        if x == 0.0 {
            // Also maps -0.0 to 0 so that output does not depend on the sign of zero.
            self.buf.push(b'0');
        } else if x.is_finite() {
            let s = self.ryu.format_finite(x).as_bytes();
            let s = s.strip_suffix(b".0").unwrap_or(s);
            self.buf.extend_from_slice(s);
        } else if x.is_nan() {
            self.buf.extend_from_slice(b"nan");
        } else if x > 0.0 {
            self.buf.extend_from_slice(b"inf");
        } else {
            self.buf.extend_from_slice(b"-inf");
        }
        self.maybe_flush()
    }

    /// Little-endian bytes of an `i32`.
    #[inline]
    pub(crate) fn i32_le(&mut self, v: i32) -> io::Result<()> {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self.maybe_flush()
    }

    /// Little-endian bytes of a `u64`.
    #[inline]
    pub(crate) fn u64_le(&mut self, v: u64) -> io::Result<()> {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self.maybe_flush()
    }

    /// Little-endian bytes of an `i64`.
    #[inline]
    pub(crate) fn i64_le(&mut self, v: i64) -> io::Result<()> {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self.maybe_flush()
    }

    /// Little-endian bytes of an `f64`.
    #[inline]
    pub(crate) fn f64_le(&mut self, v: f64) -> io::Result<()> {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self.maybe_flush()
    }

    /// Little-endian bytes of a `u32`.
    #[inline]
    pub(crate) fn u32_le(&mut self, v: u32) -> io::Result<()> {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self.maybe_flush()
    }

    /// Writes records `0..n` with `f`, formatted in parallel by chunks of [`RECORD_CHUNK`]
    /// into buffers of their own and written in order, a window of [`RECORD_WINDOW`]
    /// chunks formatted while the window before it is written: the bytes are those of one
    /// loop over the records, whatever the number of threads. Records that fit in one chunk
    /// are that loop (a board's thousands of small entity blocks spent half their time
    /// handing tasks to threads).
    pub(crate) fn par_records<F>(&mut self, n: usize, f: F) -> io::Result<()>
    where
        F: Fn(&mut Out, usize) -> io::Result<()> + Sync,
    {
        use rayon::prelude::*;
        if n <= RECORD_CHUNK {
            for i in 0..n {
                f(self, i)?;
            }
            return Ok(());
        }
        type Window = Vec<io::Result<Vec<u8>>>;
        let format = |start: usize| -> Window {
            let end = n.min(start + RECORD_CHUNK * RECORD_WINDOW);
            let starts: Vec<usize> = (start..end).step_by(RECORD_CHUNK).collect();
            starts
                .into_par_iter()
                .map(|s| {
                    let mut buf = Vec::new();
                    let mut out = Out::new(&mut buf);
                    for i in s..end.min(s + RECORD_CHUNK) {
                        f(&mut out, i)?;
                    }
                    out.finish()?;
                    Ok(buf)
                })
                .collect()
        };
        // each window is formatted while the one before it is written
        let step = RECORD_CHUNK * RECORD_WINDOW;
        let mut pending: Option<Window> = None;
        let mut start = 0;
        while start < n || pending.is_some() {
            let mut next: Option<Window> = None;
            let mut written = Ok(());
            rayon::in_place_scope(|sc| {
                if start < n {
                    let slot = &mut next;
                    let format = &format;
                    sc.spawn(move |_| *slot = Some(format(start)));
                }
                if let Some(bufs) = pending.take() {
                    written = bufs.into_iter().try_for_each(|b| self.bytes(&b?));
                }
            });
            written?;
            pending = next;
            start += step;
        }
        Ok(())
    }

    /// Passes everything buffered on.
    pub(crate) fn finish(mut self) -> io::Result<()> {
        self.inner.write_all(&self.buf)?;
        self.buf.clear();
        self.inner.flush()
    }
}
