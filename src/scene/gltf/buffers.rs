//! Buffer data: the GLB BIN chunk, base64 data: URIs, and external files.
//!
//! The crate's own importer decodes every image (one missing texture fails the
//! load) and panics on a percent-escape that is not UTF-8, so buffers are loaded
//! here: URIs are percent-decoded by hand (spaces and Unicode in file names), files
//! are resolved relative to the .gltf, at most `byteLength` bytes are read, and a
//! buffer shorter than its `byteLength` is an error. Images are never read.

use super::Report;
use std::io::Read;
use std::path::Path;

/// Loads every buffer; a buffer that cannot be loaded is `None` and an error is
/// recorded. Each loaded buffer has exactly `byteLength` bytes.
pub(super) fn load(
    path: &Path,
    root: &gltf::json::Root,
    bin: Option<&[u8]>,
    report: &mut Report,
) -> Vec<Option<Vec<u8>>> {
    let dir = path.parent().unwrap_or(Path::new(""));
    root.buffers
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let want = b.byte_length.0;
            let loaded = match b.uri.as_deref() {
                None => from_bin(i, bin, want),
                Some(uri) if uri.starts_with("data:") => from_data_uri(uri, want),
                Some(uri) => from_file(dir, uri, want),
            };
            match loaded {
                Ok(data) => Some(data),
                Err(m) => {
                    report.error(format!("buffer {i}: {m}"));
                    None
                }
            }
        })
        .collect()
}

fn short(have: usize, want: u64, source: &str) -> String {
    format!("byteLength is {want} but {source} has only {have} bytes")
}

fn from_bin(i: usize, bin: Option<&[u8]>, want: u64) -> Result<Vec<u8>, String> {
    let Some(bin) = bin.filter(|_| i == 0) else {
        return Err(if i == 0 {
            "has no uri and the file has no GLB BIN chunk to hold it".into()
        } else {
            "has no uri (only buffer 0 of a GLB may use the BIN chunk)".into()
        });
    };
    if (bin.len() as u64) < want {
        return Err(short(bin.len(), want, "the GLB BIN chunk"));
    }
    Ok(bin[..want as usize].to_vec())
}

fn from_data_uri(uri: &str, want: u64) -> Result<Vec<u8>, String> {
    let Some((header, data)) = uri["data:".len()..].split_once(',') else {
        return Err("the data: URI has no ',' before its data".into());
    };
    if !header.ends_with(";base64") {
        return Err(format!(
            "the data: URI is not base64-encoded (its header {header:?} lacks ';base64')"
        ));
    }
    let bytes = decode_base64(data)?;
    if (bytes.len() as u64) < want {
        return Err(short(bytes.len(), want, "its data: URI"));
    }
    let mut bytes = bytes;
    bytes.truncate(want as usize);
    Ok(bytes)
}

fn from_file(dir: &Path, uri: &str, want: u64) -> Result<Vec<u8>, String> {
    if let Some(scheme) = uri_scheme(uri) {
        return Err(format!(
            "URI {uri:?} uses the scheme {scheme:?}; only relative file paths and data: URIs are supported"
        ));
    }
    let rel = percent_decode(uri).map_err(|m| format!("URI {uri:?}: {m}"))?;
    let rel = rel.split(['?', '#']).next().unwrap_or_default();
    let full = dir.join(rel);
    let file = std::fs::File::open(&full)
        .map_err(|e| format!("cannot open {uri:?} ({}): {e}", full.display()))?;
    let mut data = Vec::new();
    file.take(want)
        .read_to_end(&mut data)
        .map_err(|e| format!("cannot read {uri:?} ({}): {e}", full.display()))?;
    if (data.len() as u64) < want {
        return Err(short(data.len(), want, &format!("file {uri:?}")));
    }
    Ok(data)
}

/// `http`, `file`... for URIs with a scheme; None for relative references (a single
/// letter is taken as a Windows drive, not a scheme).
fn uri_scheme(uri: &str) -> Option<&str> {
    let (scheme, _) = uri.split_once(':')?;
    let ok = scheme.len() > 1
        && scheme.starts_with(|c: char| c.is_ascii_alphabetic())
        && scheme
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c));
    ok.then_some(scheme)
}

/// Decodes `%XX` escapes; the result must be UTF-8.
pub(super) fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("malformed percent-escape at character {i}"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| "percent-escapes do not decode to UTF-8 text".into())
}

fn base64_value(c: u8) -> Option<u32> {
    Some(match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' | b'-' => 62,
        b'/' | b'_' => 63,
        _ => return None,
    } as u32)
}

/// Standard or URL-safe base64, padding optional.
pub(super) fn decode_base64(s: &str) -> Result<Vec<u8>, String> {
    let data = s.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(data.len() / 4 * 3 + 3);
    let mut acc = 0u32;
    let mut bits = 0;
    for (i, &c) in data.iter().enumerate() {
        let v = base64_value(c).ok_or_else(|| {
            format!(
                "the data: URI is not valid base64 (character {:?} at position {i})",
                c as char
            )
        })?;
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    if data.len() % 4 == 1 {
        return Err("the data: URI is not valid base64 (its length is wrong)".into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips() {
        assert_eq!(decode_base64("AA==").unwrap(), vec![0]);
        assert_eq!(decode_base64("AAAAAA==").unwrap(), vec![0, 0, 0, 0]);
        assert_eq!(decode_base64("TWFu").unwrap(), b"Man");
        assert_eq!(decode_base64("TWE").unwrap(), b"Ma");
        assert!(decode_base64("A-B*").is_err());
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(
            percent_decode("Box%20With%20Spaces.bin").unwrap(),
            "Box With Spaces.bin"
        );
        assert_eq!(
            percent_decode("Unicode%E2%9D%A4.bin").unwrap(),
            "Unicode❤.bin"
        );
        assert!(percent_decode("bad%zz").is_err());
        assert!(percent_decode("bad%ff%fe").is_err());
        assert!(percent_decode("cut%2").is_err());
    }

    #[test]
    fn schemes() {
        assert_eq!(uri_scheme("http://x/y.bin"), Some("http"));
        assert_eq!(uri_scheme("C:/x.bin"), None);
        assert_eq!(uri_scheme("a b.bin"), None);
    }
}
