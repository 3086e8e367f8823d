//! STL reading, ASCII and binary, into a [`TriangleSoup`] that keeps where each triangle came
//! from (its index in the file, and for ASCII its line).
//!
//! The format is decided by size, not by the leading `solid` (many binary files start with it):
//! a file whose length is exactly `84 + 50 n` for the count `n` in its header is binary.
use glam::DVec3;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StlFormat {
    Ascii,
    Binary,
}

/// Triangles as read, unwelded, in file order.
#[derive(Debug, Clone)]
pub struct TriangleSoup {
    pub triangles: Vec<[DVec3; 3]>,
    /// For ASCII files: the line of each facet's `facet` keyword (1-based).
    pub lines: Option<Vec<u32>>,
    pub format: StlFormat,
}

#[derive(Debug, thiserror::Error)]
pub enum StlError {
    /// The cause follows in the error's chain (`{:#}`), not in this message as well.
    #[error("cannot read")]
    Io(#[from] std::io::Error),
    #[error("the file is empty")]
    Empty,
    #[error("truncated binary STL: the header declares {declared} triangles ({expected} bytes) but the file has {actual} bytes ({complete} complete triangles)")]
    Truncated { declared: u64, expected: u64, actual: u64, complete: u64 },
    #[error("binary STL header is cut short: {0} bytes, at least 84 needed")]
    ShortHeader(u64),
    #[error("triangle {triangle}{} has a non-finite coordinate ({value})", line.map(|l| format!(" (line {l})")).unwrap_or_default())]
    NonFinite { triangle: usize, line: Option<u32>, value: f64 },
    #[error("line {line}: {message}")]
    Syntax { line: u32, message: String },
    #[error("the file holds no triangles")]
    NoTriangles,
}

pub fn read_stl(path: &Path) -> Result<TriangleSoup, StlError> {
    let bytes = std::fs::read(path)?;
    parse_stl(&bytes)
}

pub fn parse_stl(bytes: &[u8]) -> Result<TriangleSoup, StlError> {
    if bytes.is_empty() {
        return Err(StlError::Empty);
    }
    let looks_ascii = {
        let start = bytes.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(bytes.len());
        bytes[start..].starts_with(b"solid")
    };
    let len = bytes.len() as u64;
    if len >= 84 {
        let declared = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as u64;
        let expected = 84 + 50 * declared;
        if expected == len {
            return parse_binary(bytes, declared as usize);
        }
        if looks_ascii && is_text(bytes) {
            return parse_ascii(bytes);
        }
        return Err(StlError::Truncated { declared, expected, actual: len, complete: (len - 84) / 50 });
    }
    if looks_ascii && is_text(bytes) {
        return parse_ascii(bytes);
    }
    Err(StlError::ShortHeader(len))
}

fn is_text(bytes: &[u8]) -> bool {
    !bytes.iter().take(4096).any(|&b| b == 0 || (b < 32 && !b.is_ascii_whitespace()))
}

fn parse_binary(bytes: &[u8], n: usize) -> Result<TriangleSoup, StlError> {
    if n == 0 {
        return Err(StlError::NoTriangles);
    }
    let mut triangles = Vec::with_capacity(n);
    for (t, rec) in bytes[84..].chunks_exact(50).enumerate() {
        let f = |k: usize| f32::from_le_bytes(rec[k * 4..k * 4 + 4].try_into().unwrap()) as f64;
        let mut tri = [DVec3::ZERO; 3];
        for (v, p) in tri.iter_mut().enumerate() {
            let base = 3 + 3 * v;
            *p = DVec3::new(f(base), f(base + 1), f(base + 2));
            if let Some(bad) = p.to_array().into_iter().find(|c| !c.is_finite()) {
                return Err(StlError::NonFinite { triangle: t, line: None, value: bad });
            }
        }
        triangles.push(tri);
    }
    Ok(TriangleSoup { triangles, lines: None, format: StlFormat::Binary })
}

fn parse_ascii(bytes: &[u8]) -> Result<TriangleSoup, StlError> {
    let text = String::from_utf8_lossy(bytes);
    let mut triangles = Vec::new();
    let mut lines = Vec::new();
    let mut current: Vec<DVec3> = Vec::with_capacity(3);
    let mut facet_line: Option<u32> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = (i + 1) as u32;
        let mut words = raw.split_whitespace();
        let Some(key) = words.next() else { continue };
        match key.to_ascii_lowercase().as_str() {
            "facet" => {
                if facet_line.is_some() {
                    return Err(syntax(line, "'facet' before the previous facet's 'endfacet'"));
                }
                facet_line = Some(line);
                current.clear();
            }
            "vertex" => {
                if facet_line.is_none() {
                    return Err(syntax(line, "'vertex' outside a facet"));
                }
                let mut c = [0.0; 3];
                for slot in c.iter_mut() {
                    let w = words.next().ok_or_else(|| syntax(line, "'vertex' needs 3 coordinates"))?;
                    *slot = w.parse::<f64>().map_err(|_| syntax(line, &format!("'{w}' is not a number")))?;
                }
                let p = DVec3::from_array(c);
                if let Some(bad) = c.into_iter().find(|x| !x.is_finite()) {
                    return Err(StlError::NonFinite { triangle: triangles.len(), line: Some(line), value: bad });
                }
                current.push(p);
            }
            "endfacet" => {
                let Some(fl) = facet_line.take() else {
                    return Err(syntax(line, "'endfacet' without 'facet'"));
                };
                if current.len() != 3 {
                    return Err(syntax(fl, &format!("facet has {} vertices, not 3", current.len())));
                }
                triangles.push([current[0], current[1], current[2]]);
                lines.push(fl);
            }
            "solid" | "endsolid" | "outer" | "endloop" => {}
            other => return Err(syntax(line, &format!("unexpected '{other}'"))),
        }
    }
    if let Some(fl) = facet_line {
        return Err(syntax(fl, "facet is not closed by 'endfacet' (file cut short?)"));
    }
    if triangles.is_empty() {
        return Err(StlError::NoTriangles);
    }
    Ok(TriangleSoup { triangles, lines: Some(lines), format: StlFormat::Ascii })
}

fn syntax(line: u32, message: &str) -> StlError {
    StlError::Syntax { line, message: message.to_string() }
}

/// Binary STL bytes for `triangles` (used by tests and the fixture generator).
pub fn to_binary_stl(triangles: &[[DVec3; 3]]) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + 50 * triangles.len());
    let mut header = [0u8; 80];
    header[..9].copy_from_slice(b"hexsculpt");
    out.extend_from_slice(&header);
    out.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
        for v in std::iter::once(n).chain(t.iter().copied()) {
            for c in v.to_array() {
                out.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// ASCII STL text for `triangles`, with full f64 precision.
pub fn to_ascii_stl(triangles: &[[DVec3; 3]]) -> String {
    let mut s = String::from("solid hexsculpt\n");
    for t in triangles {
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
        s += &format!("facet normal {:e} {:e} {:e}\n outer loop\n", n.x, n.y, n.z);
        for v in t {
            s += &format!("  vertex {:?} {:?} {:?}\n", v.x, v.y, v.z);
        }
        s += " endloop\nendfacet\n";
    }
    s += "endsolid hexsculpt\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> Vec<[DVec3; 3]> {
        vec![[DVec3::ZERO, DVec3::X, DVec3::Y]; 3]
    }

    #[test]
    fn binary_that_starts_with_solid_is_binary() {
        let mut b = to_binary_stl(&tri());
        b[..5].copy_from_slice(b"solid");
        let s = parse_stl(&b).unwrap();
        assert_eq!(s.format, StlFormat::Binary);
        assert_eq!(s.triangles.len(), 3);
    }

    #[test]
    fn truncated_binary_names_counts() {
        let b = to_binary_stl(&tri());
        let e = parse_stl(&b[..b.len() - 7]).unwrap_err();
        assert!(matches!(e, StlError::Truncated { declared: 3, complete: 2, .. }), "{e}");
    }

    #[test]
    fn ascii_roundtrip_and_errors() {
        let s = to_ascii_stl(&tri());
        let soup = parse_stl(s.as_bytes()).unwrap();
        assert_eq!(soup.format, StlFormat::Ascii);
        assert_eq!(soup.lines.as_ref().unwrap()[1], 9);
        let bad = s.replacen("vertex 0.0 0.0 0.0", "vertex 0.0 nan 0.0", 1);
        assert!(matches!(parse_stl(bad.as_bytes()), Err(StlError::NonFinite { triangle: 0, line: Some(4), .. })));
        let bad = s.replacen("vertex 1.0 0.0 0.0", "vertex 1.0 x 0.0", 1);
        let e = parse_stl(bad.as_bytes()).unwrap_err();
        assert_eq!(e.to_string(), "line 5: 'x' is not a number");
        assert!(matches!(parse_stl(&s.as_bytes()[..s.len() - 40]), Err(StlError::Syntax { .. })));
        assert!(matches!(parse_stl(b""), Err(StlError::Empty)));
    }

    #[test]
    fn binary_nan_names_triangle() {
        let mut t = tri();
        t[2][1].y = f64::NAN;
        assert!(matches!(parse_stl(&to_binary_stl(&t)), Err(StlError::NonFinite { triangle: 2, .. })));
    }
}
