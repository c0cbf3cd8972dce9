//! Mesh files: a small Wavefront OBJ reader (for the Ravens meshes) and the
//! text format of the precomputed convex decompositions shipped in
//! `assets/hulls/`.
//!
//! The hull format is line-based and exact (`f32` printed with enough digits
//! to round-trip):
//!
//! ```text
//! # comment
//! part
//! v x y z
//! f a b c        (0-based indices into this part's vertices)
//! end
//! ```
//!
//! Each part is one convex piece; its triangles are the piece's convex hull
//! with outward normals. Coordinates are in mesh units, already centred
//! (see `examples/decompose.rs`); the simulator scales them when loading.

use crate::error::SimError;

/// One named object of an OBJ file: its vertices and triangles (0-based,
/// local to this object).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjObject {
    /// The name after `o`, or empty for vertices before any `o` line.
    pub name: String,
    /// Vertex positions.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles (polygons are fanned), indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// Parses an OBJ text into its objects. Only `o`, `v` and `f` matter; `f`
/// accepts `i`, `i/t`, `i/t/n` and `i//n` tokens. OBJ indices are global and
/// 1-based; the result re-indexes each object's vertices locally.
pub fn parse_obj(text: &str) -> Result<Vec<ObjObject>, SimError> {
    let mut global: Vec<[f32; 3]> = Vec::new();
    // (name, global face indices)
    let mut objects: Vec<(String, Vec<[u32; 3]>)> = vec![(String::new(), Vec::new())];
    for (line_no, line) in text.lines().enumerate() {
        let mut tokens = line.split_whitespace();
        let bad = |what: &str| SimError::Asset(format!("OBJ line {}: {what}: {line}", line_no + 1));
        match tokens.next() {
            Some("o") => objects.push((tokens.collect::<Vec<_>>().join(" "), Vec::new())),
            Some("v") => {
                let mut v = [0.0f32; 3];
                for c in &mut v {
                    *c = tokens
                        .next()
                        .and_then(|t| t.parse().ok())
                        .ok_or_else(|| bad("a vertex needs three numbers"))?;
                }
                global.push(v);
            }
            Some("f") => {
                let mut idx = Vec::new();
                for t in tokens {
                    let first = t.split('/').next().unwrap_or("");
                    let i: i64 = first.parse().map_err(|_| bad("bad face index"))?;
                    let i = if i < 0 {
                        global.len() as i64 + i
                    } else {
                        i - 1
                    };
                    if i < 0 || i as usize >= global.len() {
                        return Err(bad("face index out of range"));
                    }
                    idx.push(i as u32);
                }
                if idx.len() < 3 {
                    return Err(bad("a face needs at least three vertices"));
                }
                let faces = &mut objects.last_mut().expect("never empty").1;
                for k in 1..idx.len() - 1 {
                    faces.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    for (name, faces) in objects {
        if faces.is_empty() {
            continue;
        }
        let mut map = std::collections::BTreeMap::new();
        let mut obj = ObjObject {
            name,
            ..Default::default()
        };
        for f in faces {
            let mut t = [0u32; 3];
            for (k, &g) in f.iter().enumerate() {
                let next = map.len() as u32;
                let local = *map.entry(g).or_insert(next);
                if local == next {
                    obj.vertices.push(global[g as usize]);
                }
                t[k] = local;
            }
            obj.triangles.push(t);
        }
        out.push(obj);
    }
    if out.is_empty() {
        return Err(SimError::Asset("OBJ text has no faces".into()));
    }
    Ok(out)
}

/// One convex piece of a decomposition: its hull vertices and triangles.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HullPart {
    /// Hull vertices.
    pub vertices: Vec<[f32; 3]>,
    /// Hull triangles with outward normals, indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// Writes parts in the hull text format, with a header comment.
pub fn write_hulls(header: &str, parts: &[HullPart]) -> String {
    let mut s = String::new();
    for line in header.lines() {
        s.push_str("# ");
        s.push_str(line);
        s.push('\n');
    }
    for p in parts {
        s.push_str("part\n");
        for v in &p.vertices {
            s.push_str(&format!("v {:?} {:?} {:?}\n", v[0], v[1], v[2]));
        }
        for t in &p.triangles {
            s.push_str(&format!("f {} {} {}\n", t[0], t[1], t[2]));
        }
        s.push_str("end\n");
    }
    s
}

/// Parses the hull text format.
pub fn parse_hulls(text: &str) -> Result<Vec<HullPart>, SimError> {
    let mut parts = Vec::new();
    let mut current: Option<HullPart> = None;
    for (line_no, line) in text.lines().enumerate() {
        let bad =
            |what: &str| SimError::Asset(format!("hull line {}: {what}: {line}", line_no + 1));
        let mut tokens = line.split_whitespace();
        match tokens.next() {
            None => {}
            Some(t) if t.starts_with('#') => {}
            Some("part") => {
                if current.is_some() {
                    return Err(bad("`part` before the previous `end`"));
                }
                current = Some(HullPart::default());
            }
            Some("v") => {
                let p = current.as_mut().ok_or_else(|| bad("`v` outside a part"))?;
                let mut v = [0.0f32; 3];
                for c in &mut v {
                    *c = tokens
                        .next()
                        .and_then(|t| t.parse().ok())
                        .ok_or_else(|| bad("a vertex needs three numbers"))?;
                }
                p.vertices.push(v);
            }
            Some("f") => {
                let p = current.as_mut().ok_or_else(|| bad("`f` outside a part"))?;
                let mut t = [0u32; 3];
                for c in &mut t {
                    *c = tokens
                        .next()
                        .and_then(|t| t.parse().ok())
                        .ok_or_else(|| bad("a face needs three indices"))?;
                    if *c as usize >= p.vertices.len() {
                        return Err(bad("face index out of range"));
                    }
                }
                p.triangles.push(t);
            }
            Some("end") => {
                let p = current.take().ok_or_else(|| bad("`end` outside a part"))?;
                if p.triangles.len() < 4 {
                    return Err(bad("a convex part needs at least four triangles"));
                }
                parts.push(p);
            }
            Some(_) => return Err(bad("unknown line")),
        }
    }
    if current.is_some() {
        return Err(SimError::Asset("hull text ends inside a part".into()));
    }
    if parts.is_empty() {
        return Err(SimError::Asset("hull text has no parts".into()));
    }
    Ok(parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_faces_are_fanned_and_reindexed() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\no second\nv 5 5 5\nf 2/1/1 3 4 5\n";
        let objs = parse_obj(text).unwrap();
        assert_eq!(objs.len(), 1);
        assert_eq!(objs[0].name, "second");
        assert_eq!(objs[0].vertices.len(), 4);
        assert_eq!(objs[0].triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(objs[0].vertices[3], [5.0, 5.0, 5.0]);
    }

    #[test]
    fn obj_rejects_bad_index() {
        assert!(parse_obj("v 0 0 0\nf 1 2 3\n").is_err());
    }

    #[test]
    fn hulls_round_trip_exactly() {
        let part = HullPart {
            vertices: vec![
                [0.1, 0.2, 0.3],
                [1.0 / 3.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            triangles: vec![[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]],
        };
        let text = write_hulls("test\nheader", std::slice::from_ref(&part));
        assert_eq!(parse_hulls(&text).unwrap(), vec![part]);
        assert!(parse_hulls("part\nv 0 0 0\n").is_err());
    }
}
