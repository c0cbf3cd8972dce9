//! Precomputes the convex decompositions the simulator ships, so that no
//! reset ever runs VHACD (DESIGN.md §6: the O takes ~143 ms).
//!
//! Run from the repository root:
//!
//! ```text
//! cargo run -p explorllm-sim --release --example decompose
//! ```
//!
//! It reads `host/sim/assets/ravens/` and writes `host/sim/assets/hulls/`:
//! - letters (`kitting/NN.obj`): centred on their bounding box, decomposed
//!   by parry's VHACD with default parameters;
//! - the bowl (`bowl/cup.obj`): that file is itself already a convex
//!   decomposition (14 objects), so each object becomes one hull; the whole
//!   is centred in x and y and put on z = 0 (the raw mesh is off-centre,
//!   DESIGN.md §6).
//!
//! All coordinates stay in mesh units; the simulator scales when loading.

use explorllm_sim::mesh::{HullPart, parse_obj, write_hulls};
use parry3d::math::Vector;
use parry3d::transformation::vhacd::{VHACD, VHACDParameters};
use std::path::Path;
use std::time::Instant;

fn bbox(points: impl Iterator<Item = [f32; 3]>) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::MAX; 3];
    let mut hi = [f32::MIN; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn hull_of(points: &[Vector]) -> anyhow::Result<HullPart> {
    let (v, t) = parry3d::transformation::try_convex_hull(points)
        .map_err(|e| anyhow::anyhow!("convex hull failed: {e:?}"))?;
    Ok(HullPart {
        vertices: v.iter().map(|p| [p.x, p.y, p.z]).collect(),
        triangles: t,
    })
}

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let out_dir = root.join("hulls");
    std::fs::create_dir_all(&out_dir)?;

    for code in ["00", "01", "05", "12", "13", "14", "15", "16"] {
        let src = root.join(format!("ravens/kitting/{code}.obj"));
        let objs = parse_obj(&std::fs::read_to_string(&src)?)?;
        let mut verts: Vec<[f32; 3]> = Vec::new();
        let mut tris: Vec<[u32; 3]> = Vec::new();
        for o in &objs {
            let base = verts.len() as u32;
            verts.extend(&o.vertices);
            tris.extend(
                o.triangles
                    .iter()
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
            );
        }
        let (lo, hi) = bbox(verts.iter().copied());
        let c = [
            0.5 * (lo[0] + hi[0]),
            0.5 * (lo[1] + hi[1]),
            0.5 * (lo[2] + hi[2]),
        ];
        let points: Vec<Vector> = verts
            .iter()
            .map(|v| Vector::new(v[0] - c[0], v[1] - c[1], v[2] - c[2]))
            .collect();
        let t0 = Instant::now();
        let params = VHACDParameters::default();
        let decomp = VHACD::decompose(&params, &points, &tris, true);
        let mut parts = Vec::new();
        for (pv, _) in decomp.compute_exact_convex_hulls(&points, &tris) {
            parts.push(hull_of(&pv)?);
        }
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let header = format!(
            "Convex decomposition of Ravens kitting/{code}.obj (Apache-2.0, see ../ravens/NOTICE.md).\n\
             Centred on its bounding box; mesh units. parry3d VHACD, default parameters.\n\
             Written by host/sim/examples/decompose.rs; do not edit."
        );
        std::fs::write(
            out_dir.join(format!("{code}.hulls")),
            write_hulls(&header, &parts),
        )?;
        println!("kitting/{code}.obj: {} parts in {ms:.0} ms", parts.len());
    }

    let objs = parse_obj(&std::fs::read_to_string(root.join("ravens/bowl/cup.obj"))?)?;
    let (lo, hi) = bbox(objs.iter().flat_map(|o| o.vertices.iter().copied()));
    let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]];
    let mut parts = Vec::new();
    for o in &objs {
        let points: Vec<Vector> = o
            .vertices
            .iter()
            .map(|v| Vector::new(v[0] - c[0], v[1] - c[1], v[2] - c[2]))
            .collect();
        parts.push(hull_of(&points)?);
    }
    let header = "Convex parts of Ravens bowl/cup.obj (Apache-2.0, see ../ravens/NOTICE.md):\n\
                  one hull per object of the file; centred in x, y, bottom at z = 0; metres, unscaled.\n\
                  Written by host/sim/examples/decompose.rs; do not edit.";
    std::fs::write(out_dir.join("bowl.hulls"), write_hulls(header, &parts))?;
    println!(
        "bowl/cup.obj: {} parts, centre offset ({:.4}, {:.4}, {:.4})",
        parts.len(),
        c[0],
        c[1],
        c[2]
    );
    Ok(())
}
