//! Long-horizon planners for the Socratic Models and Inner Monologue
//! baselines: the LH instruction is split into SH commands, each executed
//! by the short-horizon agent.

use explorllm_api::{ObjectKind, PluginError, PolicyObject};

/// Splits a long-horizon instruction into short-horizon commands.
pub trait Planner: Send {
    /// Commands for the objects in view. `placed[i]` is true for letters the
    /// success check already found in their target bowl (Inner Monologue's
    /// feedback); a planner plans only for the others.
    fn plan(
        &mut self,
        instruction: &str,
        objects: &[PolicyObject],
        placed: &[bool],
    ) -> Result<Vec<String>, PluginError>;
}

/// The offline planner: one "Pick the {letter} and place it in the {colour}
/// bowl" per letter not yet placed, in slot order, the bowl being the one of
/// the letter's colour ("the bowl of the corresponding color"). This is the
/// decomposition the LLM planner prompt asks for; an LLM-backed planner can
/// be registered under another name.
#[derive(Debug, Clone, Copy, Default)]
pub struct TemplatePlanner;

impl Planner for TemplatePlanner {
    fn plan(
        &mut self,
        instruction: &str,
        objects: &[PolicyObject],
        placed: &[bool],
    ) -> Result<Vec<String>, PluginError> {
        let lower = instruction.to_lowercase();
        if !(lower.contains("letter") && lower.contains("bowl")) {
            return Err(PluginError::InvalidInput(format!(
                "the template planner splits \"put all letters in the bowl of the corresponding color\", not `{instruction}`"
            )));
        }
        let mut out = Vec::new();
        for (i, o) in objects.iter().enumerate() {
            if o.kind != ObjectKind::Letter || placed.get(i).copied().unwrap_or(false) {
                continue;
            }
            if objects
                .iter()
                .any(|b| b.kind == ObjectKind::Bowl && b.color == o.color)
            {
                out.push(format!(
                    "Pick the {} and place it in the {} bowl",
                    o.name, o.color
                ));
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use explorllm_api::{BBox, Point};

    fn obj(kind: ObjectKind, name: &str, color: &str) -> PolicyObject {
        PolicyObject {
            label: format!("{color} {name}"),
            kind,
            name: name.into(),
            color: color.into(),
            centre: Point::default(),
            bbox: BBox::default(),
            present: true,
        }
    }

    #[test]
    fn template_planner_skips_placed_letters() {
        let objects = vec![
            obj(ObjectKind::Letter, "O", "blue"),
            obj(ObjectKind::Letter, "R", "green"),
            obj(ObjectKind::Bowl, "bowl", "green"),
            obj(ObjectKind::Bowl, "bowl", "blue"),
        ];
        let mut p = TemplatePlanner;
        let plan = p
            .plan(
                "Put all letters in the bowl of the corresponding color",
                &objects,
                &[false, true],
            )
            .unwrap();
        assert_eq!(plan, vec!["Pick the O and place it in the blue bowl"]);
        assert!(p.plan("dance", &objects, &[]).is_err());
    }
}
