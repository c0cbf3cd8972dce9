//! Choosing the exploration policy among the candidates (paper §IV-C: "the
//! one exhibiting the highest success rate being selected"), and the
//! reports of that choice: `selection.json` and `selection.md`.
//!
//! Every built candidate is evaluated as the exploration policy alone
//! (ε = 1) over the same episodes; the ranking is by success rate, then
//! lower low-level error rate, then fewer sandbox faults, then fewer
//! repaired maps, then the lower seed (so ties are broken the same way
//! every time). Candidates that did not build are listed with the reason.

use serde::Serialize;

use crate::codegen::{BuildOutcome, Candidate};

/// How one candidate did as the exploration policy alone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Score {
    /// Episodes run.
    pub episodes: u32,
    /// Fraction of episodes the simulator reported as successful.
    pub success_rate: f64,
    /// Fraction of episodes that failed with at least one low-level error.
    pub low_level_error_rate: f64,
    /// Fraction of episodes that failed with high-level errors only.
    pub high_level_error_rate: f64,
    /// Policy calls stopped by the sandbox or refused by the guest.
    pub sandbox_faults: u64,
    /// Affordance maps the host had to repair before sampling.
    pub map_repairs: u64,
    /// Mean steps per episode.
    pub mean_steps: f64,
    /// Wall time of the evaluation, seconds.
    pub wall_s: f64,
}

/// One row of the selection.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// The candidate as generated.
    pub candidate: Candidate,
    /// Its evaluation; `None` when it did not build.
    pub score: Option<Score>,
    /// When the evaluation itself could not run, why.
    pub eval_error: Option<String>,
    /// Where the component was copied in the output folder.
    pub component: Option<String>,
}

/// The whole selection.
#[derive(Debug, Clone, Serialize)]
pub struct Selection {
    /// `sh` or `lh`.
    pub task: String,
    /// Model named in the requests.
    pub model: String,
    /// Where the answers came from (mode and backend or cassettes).
    pub llm: String,
    /// Provenance note of the answers, for people.
    pub provenance: String,
    /// Evaluation episodes per candidate.
    pub episodes: u32,
    /// Seed of the evaluation episodes (the same scenes for every candidate).
    pub eval_seed: u64,
    /// The detector used in evaluation.
    pub detector: String,
    /// Every candidate.
    pub rows: Vec<Row>,
    /// Seed of the selected candidate.
    pub selected: Option<u64>,
    /// The selected component, in the output folder.
    pub selected_component: Option<String>,
}

/// The ranking key of a row: larger is better, compared left to right.
type RankKey = (f64, f64, f64, f64, f64);

/// Index into `rows` of the best evaluated candidate (see the module docs).
pub fn choose(rows: &[Row]) -> Option<usize> {
    let key = |r: &Row| {
        r.score.as_ref().map(|s| {
            (
                s.success_rate,
                -s.low_level_error_rate,
                -(s.sandbox_faults as f64),
                -(s.map_repairs as f64),
                -(r.candidate.seed as f64),
            )
        })
    };
    let mut best: Option<(usize, RankKey)> = None;
    for (i, r) in rows.iter().enumerate() {
        if let Some(k) = key(r)
            && best.is_none_or(|(_, b)| k.partial_cmp(&b) == Some(std::cmp::Ordering::Greater))
        {
            best = Some((i, k));
        }
    }
    best.map(|(i, _)| i)
}

fn repairs(c: &Candidate) -> u32 {
    c.programs.iter().map(|p| p.repairs).sum()
}

fn note(c: &Candidate) -> String {
    match &c.outcome {
        BuildOutcome::Built {
            seconds, cached, ..
        } => {
            if *cached {
                "cached".to_string()
            } else {
                format!("built in {seconds:.1} s")
            }
        }
        BuildOutcome::Rejected { reason } => reason.clone(),
        BuildOutcome::CompileFailed { errors } => {
            errors.lines().next().unwrap_or("compile error").to_string()
        }
        BuildOutcome::TimedOut { detail } | BuildOutcome::OverLimit { detail } => detail.clone(),
        BuildOutcome::NoCode { program } => format!("no code for {program:?}"),
    }
}

impl Selection {
    /// A fixed-width table for the terminal.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:<4} {:<13} {:>7} {:>8} {:>8} {:>8} {:>6} {:>7}  {}\n",
            "cand",
            "build",
            "rounds",
            "success",
            "low-err",
            "high-err",
            "faults",
            "map-fix",
            "note"
        );
        for r in &self.rows {
            let c = &r.candidate;
            let mark = if self.selected == Some(c.seed) {
                "*"
            } else {
                " "
            };
            let (s, l, h, f, m) = match &r.score {
                Some(s) => (
                    format!("{:.2}", s.success_rate),
                    format!("{:.2}", s.low_level_error_rate),
                    format!("{:.2}", s.high_level_error_rate),
                    s.sandbox_faults.to_string(),
                    s.map_repairs.to_string(),
                ),
                None => ("-".into(), "-".into(), "-".into(), "-".into(), "-".into()),
            };
            let mut n = note(c);
            if let Some(e) = &r.eval_error {
                n = format!("evaluation failed: {e}");
            }
            out.push_str(&format!(
                "{mark}{:<3} {:<13} {:>7} {:>8} {:>8} {:>8} {:>6} {:>7}  {}\n",
                c.seed,
                c.outcome.word(),
                repairs(c),
                s,
                l,
                h,
                f,
                m,
                n.chars().take(70).collect::<String>()
            ));
        }
        match self.selected {
            Some(s) => out.push_str(&format!("selected: candidate {s} (*)\n")),
            None => out.push_str("selected: none (no candidate built and evaluated)\n"),
        }
        out
    }

    /// The readable report, `selection.md`.
    pub fn markdown(&self) -> String {
        let mut md = format!(
            "# Exploration-policy selection — {} task\n\n\
             Candidates generated by `{}` ({}), each built into a Wasm component and \
             evaluated as the exploration policy alone (ε = 1) on the same {} episodes \
             (seed {}, detector `{}`). Ranked by success rate, then low-level error rate, \
             then sandbox faults.\n\n> {}\n\n",
            self.task.to_uppercase(),
            self.model,
            self.llm,
            self.episodes,
            self.eval_seed,
            self.detector,
            self.provenance
        );
        md.push_str("| candidate | build | repair rounds | success | low-level err | high-level err | sandbox faults | map repairs | note |\n");
        md.push_str("|---|---|---|---|---|---|---|---|---|\n");
        for r in &self.rows {
            let c = &r.candidate;
            let sel = if self.selected == Some(c.seed) {
                " **(selected)**"
            } else {
                ""
            };
            let cells = match &r.score {
                Some(s) => format!(
                    "{:.2} | {:.2} | {:.2} | {} | {}",
                    s.success_rate,
                    s.low_level_error_rate,
                    s.high_level_error_rate,
                    s.sandbox_faults,
                    s.map_repairs
                ),
                None => "– | – | – | – | –".to_string(),
            };
            let n = r
                .eval_error
                .clone()
                .unwrap_or_else(|| note(c))
                .replace('|', "\\|");
            md.push_str(&format!(
                "| {}{sel} | {} | {} | {cells} | {n} |\n",
                c.seed,
                c.outcome.word(),
                repairs(c)
            ));
        }
        md.push_str("\n## Sources\n\n");
        for r in &self.rows {
            let c = &r.candidate;
            md.push_str(&format!("### Candidate {}\n\n", c.seed));
            for p in &c.programs {
                md.push_str(&format!(
                    "`{}` (request key `{}`{}):\n\n```rust\n{}\n```\n\n",
                    p.program.function(),
                    p.keys.last().map(|k| &k[..16]).unwrap_or("-"),
                    if p.repairs > 0 {
                        format!(", after {} repair round(s)", p.repairs)
                    } else {
                        String::new()
                    },
                    p.source.trim_end()
                ));
            }
        }
        md
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codegen::ProgramRecord;
    use crate::prompts::Program;

    fn row(seed: u64, score: Option<(f64, f64, u64)>) -> Row {
        Row {
            candidate: Candidate {
                seed,
                programs: vec![ProgramRecord {
                    program: Program::HighLevel,
                    keys: vec!["0123456789abcdef0123".into()],
                    source: "fn x() {}".into(),
                    repairs: 0,
                }],
                builds: 1,
                outcome: match score {
                    Some(_) => BuildOutcome::Built {
                        wasm: "x.wasm".into(),
                        hash: "h".into(),
                        seconds: 1.0,
                        cached: false,
                    },
                    None => BuildOutcome::Rejected {
                        reason: "unsafe".into(),
                    },
                },
            },
            score: score.map(|(s, l, f)| Score {
                episodes: 10,
                success_rate: s,
                low_level_error_rate: l,
                high_level_error_rate: 0.0,
                sandbox_faults: f,
                map_repairs: 0,
                mean_steps: 3.0,
                wall_s: 1.0,
            }),
            eval_error: None,
            component: None,
        }
    }

    #[test]
    fn ranks_by_success_then_errors_then_faults() {
        let rows = vec![
            row(0, Some((0.5, 0.3, 0))),
            row(1, Some((0.7, 0.3, 5))),
            row(2, None),
            row(3, Some((0.7, 0.2, 9))),
            row(4, Some((0.7, 0.2, 1))),
            row(5, Some((0.7, 0.2, 1))),
        ];
        assert_eq!(choose(&rows), Some(4));
        assert_eq!(choose(&rows[..3]), Some(1));
        assert_eq!(choose(&[row(2, None)]), None);
    }

    #[test]
    fn reports_name_every_candidate() {
        let sel = Selection {
            task: "sh".into(),
            model: "m".into(),
            llm: "replay".into(),
            provenance: "authored".into(),
            episodes: 10,
            eval_seed: 1,
            detector: "d".into(),
            rows: vec![row(0, Some((0.5, 0.3, 0))), row(1, None)],
            selected: Some(0),
            selected_component: None,
        };
        let t = sel.table();
        assert!(t.contains("*0"), "{t}");
        assert!(t.contains("rejected"), "{t}");
        let md = sel.markdown();
        assert!(md.contains("**(selected)**"));
        assert!(md.contains("| 1 | rejected |"));
        let json = serde_json::to_string(&sel).unwrap();
        assert!(json.contains("\"selected\":0"));
    }
}
