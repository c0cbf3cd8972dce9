//! Renders one scene of each preset to PNG, to look at.
//!
//! ```text
//! cargo run -p explorllm-sim --example render_scene -- OUT_DIR [SEED] [seen|unseen]
//! ```
//!
//! Writes `OUT_DIR/{explorllm,ravens}-{no,ao}.png` (colour) and `-depth.png`.

use explorllm_api::{InitMode, Split, TaskConfig, TaskKind};
use explorllm_sim::png_io;
use explorllm_sim::{Preset, RapierTabletop, SimSettings};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = args.next().unwrap_or_else(|| ".".into());
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0);
    let split = match args.next().as_deref() {
        Some("unseen") => Split::Unseen,
        _ => Split::Seen,
    };
    for (preset, pname) in [(Preset::Explorllm, "explorllm"), (Preset::Ravens, "ravens")] {
        for (init, iname) in [(InitMode::NoOverlap, "no"), (InitMode::AllowOverlap, "ao")] {
            let mut sim = RapierTabletop::with_settings(SimSettings {
                preset,
                ..Default::default()
            })?;
            let task = TaskConfig {
                task: TaskKind::LongHorizon,
                init,
                colors: split,
                letters: split,
                max_steps: 10,
            };
            let obs = sim.reset_episode(seed, &task)?;
            let img = &obs.image;
            let base = format!("{out}/{pname}-{iname}");
            png_io::write_rgb(Path::new(&format!("{base}.png")), img)?;
            png_io::write_depth(Path::new(&format!("{base}-depth.png")), img)?;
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
