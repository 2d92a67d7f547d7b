//! PLY meshes (ascii, binary little and big endian; any numeric property type; extra vertex
//! properties and extra elements ignored; polygon faces triangulated as fans). Every error
//! names the file and the element. Sequences of them are `scene::key_frames`.

use super::SceneError;
use glam::Vec3;
use std::path::Path;

/// A mesh read from one PLY file.
#[derive(Clone, Debug, PartialEq)]
pub struct PlyMesh {
    pub positions: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Format {
    Ascii,
    Binary { big_endian: bool },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Debug)]
enum Property {
    Scalar { name: String, ty: Scalar },
    List { name: String, count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

/// Reads the values of one file in order, ascii or binary.
struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    format: Format,
    file: &'a str,
}

impl Reader<'_> {
    fn err(&self, what: String) -> SceneError {
        SceneError::Invalid { scene: self.file.to_string(), what }
    }

    fn token(&mut self) -> Option<&str> {
        while self.pos < self.data.len() && self.data[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.data.len() && !self.data[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (self.pos > start).then(|| std::str::from_utf8(&self.data[start..self.pos]).unwrap_or(""))
    }

    /// One value as f64 (exact for every PLY type), or `None` at the end of the data.
    fn value(&mut self, ty: Scalar) -> Option<f64> {
        match self.format {
            Format::Ascii => self.token()?.parse::<f64>().ok().or(Some(f64::NAN)),
            Format::Binary { big_endian } => {
                let n = ty.size();
                let b = self.data.get(self.pos..self.pos + n)?;
                self.pos += n;
                let mut a = [0u8; 8];
                a[..n].copy_from_slice(b);
                if big_endian {
                    a[..n].reverse();
                }
                Some(match ty {
                    Scalar::I8 => a[0] as i8 as f64,
                    Scalar::U8 => a[0] as f64,
                    Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F64 => f64::from_le_bytes(a),
                })
            }
        }
    }
}

fn parse_header(data: &[u8], file: &str) -> Result<(Format, Vec<Element>, usize), SceneError> {
    let err = |what: String| SceneError::Invalid { scene: file.to_string(), what };
    let end =
        data.windows(10).position(|w| w == b"end_header").ok_or_else(|| err("not a PLY file: no end_header".into()))?;
    // Exactly one line end follows: binary data may itself begin with a 0x0a or 0x0d byte.
    let rest = &data[end + 10..];
    let body = end + 10 + if rest.starts_with(b"\r\n") { 2 } else { usize::from(rest.starts_with(b"\n")) };
    let header = std::str::from_utf8(&data[..end]).map_err(|_| err("PLY header is not text".into()))?;
    let mut lines = header.lines().map(str::trim);
    if lines.next() != Some("ply") {
        return Err(err("not a PLY file: it does not start with 'ply'".into()));
    }
    let (mut format, mut elements) = (None, Vec::<Element>::new());
    for (n, line) in lines.enumerate() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let bad = || err(format!("PLY header line {}: cannot read '{line}'", n + 2));
        match w.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Binary { big_endian: false },
                    "binary_big_endian" => Format::Binary { big_endian: true },
                    _ => return Err(err(format!("unknown PLY format '{f}'"))),
                })
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count.parse().map_err(|_| bad())?,
                props: vec![],
            }),
            ["property", "list", c, i, name] => elements.last_mut().ok_or_else(bad)?.props.push(Property::List {
                name: name.to_string(),
                count: Scalar::parse(c).ok_or_else(bad)?,
                item: Scalar::parse(i).ok_or_else(bad)?,
            }),
            ["property", ty, name] => elements
                .last_mut()
                .ok_or_else(bad)?
                .props
                .push(Property::Scalar { name: name.to_string(), ty: Scalar::parse(ty).ok_or_else(bad)? }),
            _ => return Err(bad()),
        }
    }
    Ok((format.ok_or_else(|| err("PLY header has no format line".into()))?, elements, body))
}

/// A file's bytes and its name for errors.
pub fn read_bytes(path: &Path) -> Result<(Vec<u8>, String), SceneError> {
    let file = path.display().to_string();
    let data = std::fs::read(path)
        .map_err(|e| SceneError::Invalid { scene: file.clone(), what: format!("cannot read: {e}") })?;
    Ok((data, file))
}

/// Reads one PLY file.
pub fn read(path: &Path) -> Result<PlyMesh, SceneError> {
    let (data, file) = read_bytes(path)?;
    parse(&data, &file)
}

/// Parses PLY bytes; `file` names them in errors.
pub fn parse(data: &[u8], file: &str) -> Result<PlyMesh, SceneError> {
    let (format, elements, body) = parse_header(data, file)?;
    let mut r = Reader { data, pos: body, format, file };
    let (mut positions, mut indices) = (Vec::new(), Vec::new());
    let mut saw = (false, false);
    for el in &elements {
        let is_vertex = el.name == "vertex";
        let is_face = el.name == "face";
        let xyz: Vec<Option<usize>> = ["x", "y", "z"]
            .iter()
            .map(|c| el.props.iter().position(|p| matches!(p, Property::Scalar { name, .. } if name == c)))
            .collect();
        if is_vertex {
            saw.0 = true;
            if xyz.iter().any(Option::is_none) {
                return Err(r.err("element 'vertex' lacks an x, y or z property".into()));
            }
            // A count the data cannot hold is found out by the reading; reserve no more than it could.
            positions.reserve(el.count.min(data.len() / 3));
        }
        if is_face {
            saw.1 = true;
            indices.reserve(el.count.min(data.len() / 4));
        }
        if el.props.is_empty() {
            continue; // nothing to read, however large the count
        }
        let mut vals = [0f64; 3];
        let mut poly: Vec<u32> = Vec::new();
        for i in 0..el.count {
            let short = |r: &Reader| r.err(format!("file ends inside element '{}' {i} of {}", el.name, el.count));
            for (pi, p) in el.props.iter().enumerate() {
                match p {
                    Property::Scalar { ty, .. } => {
                        let v = r.value(*ty).ok_or_else(|| short(&r))?;
                        if let Some(c) = xyz.iter().position(|&x| x == Some(pi)) {
                            vals[c] = v;
                        }
                    }
                    Property::List { name, count, item } => {
                        let n = r.value(*count).ok_or_else(|| short(&r))?;
                        if !(0.0..=1e6).contains(&n) || n.fract() != 0.0 {
                            return Err(r.err(format!("element '{}' {i}: bad list length {n}", el.name)));
                        }
                        let indices_list = is_face && (name == "vertex_indices" || name == "vertex_index");
                        poly.clear();
                        for _ in 0..n as usize {
                            let v = r.value(*item).ok_or_else(|| short(&r))?;
                            if v >= 0.0 && v.fract() == 0.0 && v < u32::MAX as f64 {
                                poly.push(v as u32);
                            } else if indices_list {
                                return Err(r.err(format!("face {i} has vertex index {v}: not a vertex number")));
                            } else {
                                poly.push(u32::MAX);
                            }
                        }
                        if indices_list {
                            if poly.len() < 3 {
                                return Err(r.err(format!("face {i} has {} vertices", poly.len())));
                            }
                            // A fan: polygons are convex in every PLY we know of.
                            indices.extend((1..poly.len() - 1).map(|k| [poly[0], poly[k], poly[k + 1]]));
                        }
                    }
                }
            }
            if is_vertex {
                let p = Vec3::new(vals[0] as f32, vals[1] as f32, vals[2] as f32);
                if !p.is_finite() {
                    return Err(r.err(format!("vertex {i} is not finite: {vals:?}")));
                }
                positions.push(p);
            }
        }
    }
    if !saw.0 || !saw.1 {
        return Err(SceneError::Invalid {
            scene: file.into(),
            what: "a PLY mesh needs 'vertex' and 'face' elements".into(),
        });
    }
    let n = positions.len();
    if let Some((t, &bad)) =
        indices.iter().enumerate().find_map(|(t, f)| f.iter().find(|&&v| v as usize >= n).map(|v| (t, v)))
    {
        return Err(SceneError::Invalid {
            scene: file.into(),
            what: format!("triangle {t} refers to vertex {bad}, but the file has {n} vertices"),
        });
    }
    Ok(PlyMesh { positions, indices })
}
