//! Standard base64 (RFC 4648, with padding), for glTF `data:` URIs.

const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Encodes `data`.
pub(crate) fn encode(data: &[u8]) -> String {
    let mut out = Vec::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(ALPHABET[(n >> 18) as usize & 63]);
        out.push(ALPHABET[(n >> 12) as usize & 63]);
        out.push(if chunk.len() > 1 {
            ALPHABET[(n >> 6) as usize & 63]
        } else {
            b'='
        });
        out.push(if chunk.len() > 2 {
            ALPHABET[n as usize & 63]
        } else {
            b'='
        });
    }
    // Only ASCII bytes were pushed.
    String::from_utf8(out).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    #[test]
    fn rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(super::encode(i.as_bytes()), o);
        }
    }
}

/// Streaming encoder: feed bytes in any chunks, get the same text as [`encode`] of the whole.
pub(crate) struct Encoder {
    carry: Vec<u8>,
}

impl Encoder {
    /// A fresh encoder.
    pub(crate) fn new() -> Self {
        Encoder {
            carry: Vec::with_capacity(3),
        }
    }

    /// Encodes `data` (after any bytes carried from the last call), passing text to `emit`.
    pub(crate) fn feed(
        &mut self,
        mut data: &[u8],
        emit: &mut dyn FnMut(&[u8]) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        while !self.carry.is_empty() && self.carry.len() < 3 && !data.is_empty() {
            self.carry.push(data[0]);
            data = &data[1..];
        }
        if self.carry.len() == 3 {
            emit(encode(&self.carry).as_bytes())?;
            self.carry.clear();
        }
        let whole = data.len() / 3 * 3;
        if whole > 0 {
            emit(encode(&data[..whole]).as_bytes())?;
        }
        self.carry.extend_from_slice(&data[whole..]);
        Ok(())
    }

    /// Encodes the bytes still carried, with padding.
    pub(crate) fn finish(
        self,
        emit: &mut dyn FnMut(&[u8]) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        if self.carry.is_empty() {
            Ok(())
        } else {
            emit(encode(&self.carry).as_bytes())
        }
    }
}

#[cfg(test)]
mod stream_tests {
    #[test]
    fn chunked_equals_whole() {
        let data: Vec<u8> = (0..=255u8).cycle().take(1000).collect();
        for chunk in [1, 2, 3, 4, 7, 64, 999] {
            let mut e = super::Encoder::new();
            let mut text = Vec::new();
            for c in data.chunks(chunk) {
                e.feed(c, &mut |b| {
                    text.extend_from_slice(b);
                    Ok(())
                })
                .unwrap();
            }
            e.finish(&mut |b| {
                text.extend_from_slice(b);
                Ok(())
            })
            .unwrap();
            assert_eq!(
                String::from_utf8(text).unwrap(),
                super::encode(&data),
                "chunk {chunk}"
            );
        }
    }
}
