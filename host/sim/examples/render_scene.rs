//! Renders one scene of each preset to PNG, to look at.
//!
//! ```text
//! cargo run -p explorllm-sim --example render_scene -- OUT_DIR [SEED]
//! ```
//!
//! Writes `OUT_DIR/{explorllm,ravens}-{no,ao}.png` (colour) and `-depth.png`.

use explorllm_api::{InitMode, Split, TaskConfig, TaskKind};
use explorllm_sim::{Preset, RapierTabletop, SimSettings};
use std::io::BufWriter;

fn write_png(
    path: &str,
    w: u32,
    h: u32,
    colour: png::ColorType,
    data: &[u8],
) -> anyhow::Result<()> {
    let f = BufWriter::new(std::fs::File::create(path)?);
    let mut enc = png::Encoder::new(f, w, h);
    enc.set_color(colour);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()?.write_image_data(data)?;
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = args.next().unwrap_or_else(|| ".".into());
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0);
    for (preset, pname) in [(Preset::Explorllm, "explorllm"), (Preset::Ravens, "ravens")] {
        for (init, iname) in [(InitMode::NoOverlap, "no"), (InitMode::AllowOverlap, "ao")] {
            let mut sim = RapierTabletop::with_settings(SimSettings {
                preset,
                ..Default::default()
            })?;
            let task = TaskConfig {
                task: TaskKind::LongHorizon,
                init,
                colors: Split::Seen,
                letters: Split::Seen,
                max_steps: 10,
            };
            let obs = sim.reset_episode(seed, &task)?;
            let img = &obs.image;
            let base = format!("{out}/{pname}-{iname}");
            write_png(
                &format!("{base}.png"),
                img.width,
                img.height,
                png::ColorType::Rgb,
                &img.rgb,
            )?;
            let d: Vec<u8> = img
                .depth
                .iter()
                .map(|z| (z / 0.05 * 255.0).clamp(0.0, 255.0) as u8)
                .collect();
            write_png(
                &format!("{base}-depth.png"),
                img.width,
                img.height,
                png::ColorType::Grayscale,
                &d,
            )?;
            for o in &obs.objects {
                println!(
                    "{pname} {iname}: {} at {:?} px, z {:.3}",
                    o.label, o.centre, o.position[2]
                );
            }
        }
    }
    Ok(())
}
