//! The versioned prompt templates of `prompts/` and the requests made from them.
//!
//! A template is a Markdown file with TOML front matter between `+++` lines
//! (`name`, `version`, `temperature`, `max_tokens`, optional `images`) and
//! sections `=== system ===` / `=== user ===`. `{{name}}` is replaced by a
//! variable; a line `{{image:FILE}}` becomes an image part (the PNG
//! `prompts/images/FILE`). Changing a template's text without bumping its
//! version still changes every key made from it, so a stale cassette misses
//! loudly instead of answering a different prompt.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use explorllm_api::TaskKind;
use serde::Deserialize;

use crate::chat::{ChatRequest, Message, Part, Role, TemplateId};

/// Why a prompt could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PromptError {
    /// A file of `prompts/` is missing or unreadable.
    #[error("prompt file {path}: {detail}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        detail: String,
    },
    /// A template is malformed.
    #[error("template {path}: {detail}")]
    Template {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
}

/// Front matter of a template.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct TemplateMeta {
    /// Name, e.g. `high-level`.
    pub name: String,
    /// Version; bump it on any change of meaning.
    pub version: u32,
    /// Sampling temperature of requests made from it.
    pub temperature: f32,
    /// Completion length cap.
    pub max_tokens: u32,
    /// Images the template shows, files under `prompts/images/`.
    #[serde(default)]
    pub images: Vec<String>,
}

/// A parsed template.
#[derive(Debug, Clone, PartialEq)]
pub struct Template {
    /// Its front matter.
    pub meta: TemplateMeta,
    /// The `system` section, if any.
    pub system: Option<String>,
    /// The `user` section.
    pub user: String,
}

/// The `prompts/` directory.
#[derive(Debug, Clone)]
pub struct Prompts {
    dir: PathBuf,
}

/// Side of an object crop in pixels, as the prompts state it (paper §III).
const CROP_SIZE_PX: usize = explorllm_api::CROP_SIZE;
/// Pixel pitch of the default workspace preset, as the prompts state it (DESIGN.md §3).
const MM_PER_PX: f32 = 2.679;

/// The three programs of a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Program {
    /// `high_level`.
    HighLevel,
    /// `pick_affordance`.
    Pick,
    /// `place_affordance`.
    Place,
}

impl Program {
    /// All three, in build order.
    pub const ALL: [Program; 3] = [Program::HighLevel, Program::Pick, Program::Place];

    /// The template that asks for this program.
    pub fn template(self) -> &'static str {
        match self {
            Program::HighLevel => "high-level",
            Program::Pick => "pick-affordance",
            Program::Place => "place-affordance",
        }
    }

    /// The function the program must define.
    pub fn function(self) -> &'static str {
        match self {
            Program::HighLevel => "high_level",
            Program::Pick => "pick_affordance",
            Program::Place => "place_affordance",
        }
    }
}

/// Short name of a task, as used in file names: `sh`, `lh`.
pub fn task_tag(task: TaskKind) -> &'static str {
    match task {
        TaskKind::ShortHorizon => "sh",
        TaskKind::LongHorizon => "lh",
    }
}

impl Prompts {
    /// Opens a prompts directory (it must hold `templates/`).
    pub fn open(dir: &Path) -> Result<Self, PromptError> {
        if !dir.join("templates").is_dir() {
            return Err(PromptError::Io {
                path: dir.join("templates"),
                detail: "not a directory; pass the repository's prompts/ folder".into(),
            });
        }
        Ok(Prompts {
            dir: dir.to_path_buf(),
        })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn read(&self, rel: &str) -> Result<String, PromptError> {
        let path = self.dir.join(rel);
        std::fs::read_to_string(&path).map_err(|e| PromptError::Io {
            path,
            detail: e.to_string(),
        })
    }

    /// Loads and parses `templates/NAME.md`.
    pub fn template(&self, name: &str) -> Result<Template, PromptError> {
        let rel = format!("templates/{name}.md");
        let text = self.read(&rel)?;
        let path = self.dir.join(&rel);
        let bad = |detail: String| PromptError::Template {
            path: path.clone(),
            detail,
        };
        let rest = text
            .strip_prefix("+++\n")
            .ok_or_else(|| bad("must start with a `+++` front matter line".into()))?;
        let (front, body) = rest
            .split_once("\n+++\n")
            .ok_or_else(|| bad("front matter is not closed by `+++`".into()))?;
        let meta: TemplateMeta = toml::from_str(front).map_err(|e| bad(e.to_string()))?;
        if meta.name != name {
            return Err(bad(format!(
                "front matter names {:?}, file is {name:?}",
                meta.name
            )));
        }
        let mut sections: BTreeMap<String, String> = BTreeMap::new();
        let mut current: Option<String> = None;
        for line in body.lines() {
            let t = line.trim();
            if let Some(s) = t.strip_prefix("=== ").and_then(|s| s.strip_suffix(" ===")) {
                current = Some(s.to_string());
                sections.entry(s.to_string()).or_default();
                continue;
            }
            if let Some(c) = &current {
                let e = sections.get_mut(c).expect("inserted above");
                e.push_str(line);
                e.push('\n');
            }
        }
        let user = sections
            .remove("user")
            .ok_or_else(|| bad("no `=== user ===` section".into()))?;
        let system = sections.remove("system");
        if let Some(other) = sections.keys().next() {
            return Err(bad(format!("unknown section {other:?}")));
        }
        Ok(Template {
            meta,
            system: system.map(|s| s.trim_end().to_string()),
            user: user.trim_end().to_string(),
        })
    }

    /// The few-shot example of `program` (`prompts/examples/*.rs`).
    pub fn example(&self, program: Program) -> Result<String, PromptError> {
        let file = match program {
            Program::HighLevel => "high_level",
            Program::Pick => "pick",
            Program::Place => "place",
        };
        Ok(self
            .read(&format!("examples/{file}.rs"))?
            .trim_end()
            .to_string())
    }

    /// Renders `template` with `vars` into messages. Unknown `{{name}}`s are an error.
    pub fn render(
        &self,
        template: &Template,
        vars: &BTreeMap<&str, String>,
    ) -> Result<Vec<Message>, PromptError> {
        let path = self
            .dir
            .join(format!("templates/{}.md", template.meta.name));
        let mut messages = Vec::new();
        if let Some(system) = &template.system {
            let text = substitute(system, vars).map_err(|d| PromptError::Template {
                path: path.clone(),
                detail: d,
            })?;
            messages.push(Message::text(Role::System, text));
        }
        let mut parts = Vec::new();
        let mut text = String::new();
        for line in template.user.lines() {
            let t = line.trim();
            if let Some(name) = t
                .strip_prefix("{{image:")
                .and_then(|s| s.strip_suffix("}}"))
            {
                if !template.meta.images.iter().any(|i| i == name) {
                    return Err(PromptError::Template {
                        path: path.clone(),
                        detail: format!("image {name:?} is not listed in the front matter"),
                    });
                }
                if !text.is_empty() {
                    parts.push(Part::Text {
                        text: std::mem::take(&mut text).trim_end().to_string(),
                    });
                }
                let png_path = self.dir.join("images").join(name);
                let png = std::fs::read(&png_path).map_err(|e| PromptError::Io {
                    path: png_path.clone(),
                    detail: format!("{e} (the prompt images are rendered by the simulator; see prompts/README.md)"),
                })?;
                parts.push(Part::Image {
                    name: name.to_string(),
                    png,
                });
                continue;
            }
            let line = substitute(line, vars).map_err(|d| PromptError::Template {
                path: path.clone(),
                detail: d,
            })?;
            text.push_str(&line);
            text.push('\n');
        }
        if !text.trim().is_empty() {
            parts.push(Part::Text {
                text: text.trim_end().to_string(),
            });
        }
        messages.push(Message {
            role: Role::User,
            parts,
        });
        Ok(messages)
    }

    /// The request asking `model` for `program` of a policy for `task`,
    /// candidate `seed`.
    pub fn request(
        &self,
        program: Program,
        task: TaskKind,
        model: &str,
        seed: u64,
    ) -> Result<ChatRequest, PromptError> {
        let template = self.template(program.template())?;
        let mut vars = BTreeMap::new();
        vars.insert("scene", self.read("scene.md")?.trim_end().to_string());
        vars.insert("api", self.read("api.md")?.trim_end().to_string());
        vars.insert("crop_size", CROP_SIZE_PX.to_string());
        vars.insert("mm_per_px", format!("{MM_PER_PX}"));
        match program {
            Program::HighLevel => {
                vars.insert(
                    "task",
                    self.read(&format!("tasks/{}.md", task_tag(task)))?
                        .trim_end()
                        .to_string(),
                );
                vars.insert("example_high_level", self.example(program)?);
            }
            Program::Pick => {
                vars.insert("example_pick", self.example(program)?);
            }
            Program::Place => {
                vars.insert("example_place", self.example(program)?);
            }
        }
        let messages = self.render(&template, &vars)?;
        Ok(ChatRequest {
            model: model.to_string(),
            messages,
            temperature: template.meta.temperature,
            seed,
            max_tokens: template.meta.max_tokens,
            template: TemplateId {
                name: template.meta.name.clone(),
                version: template.meta.version,
            },
        })
    }

    /// The follow-up to `previous` after its `answer` failed to compile
    /// with `errors`: the conversation so far, the errors, a request for the
    /// whole corrected code. Template name and version are the repair
    /// template's, the seed stays.
    pub fn repair(
        &self,
        previous: &ChatRequest,
        answer: &str,
        errors: &str,
    ) -> Result<ChatRequest, PromptError> {
        let template = self.template("repair")?;
        let mut vars = BTreeMap::new();
        vars.insert("errors", errors.to_string());
        let rendered = self.render(&template, &vars)?;
        let mut messages = previous.messages.clone();
        messages.push(Message::text(Role::Assistant, answer));
        messages.extend(rendered.into_iter().filter(|m| m.role != Role::System));
        Ok(ChatRequest {
            model: previous.model.clone(),
            messages,
            temperature: template.meta.temperature,
            seed: previous.seed,
            max_tokens: previous.max_tokens,
            template: TemplateId {
                name: format!("{}+repair", previous.template.name),
                version: template.meta.version * 1000 + previous.template.version,
            },
        })
    }

    /// A request from any other template (`command-interpreter`,
    /// `long-horizon-planner`) with the given variables.
    pub fn custom(
        &self,
        name: &str,
        vars: &BTreeMap<&str, String>,
        model: &str,
        seed: u64,
    ) -> Result<ChatRequest, PromptError> {
        let template = self.template(name)?;
        let messages = self.render(&template, vars)?;
        Ok(ChatRequest {
            model: model.to_string(),
            messages,
            temperature: template.meta.temperature,
            seed,
            max_tokens: template.meta.max_tokens,
            template: TemplateId {
                name: template.meta.name.clone(),
                version: template.meta.version,
            },
        })
    }
}

/// Replaces every `{{name}}` in `text`; an unknown name is an error.
fn substitute(text: &str, vars: &BTreeMap<&str, String>) -> Result<String, String> {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after
            .find("}}")
            .ok_or_else(|| format!("unclosed `{{{{` in {:?}", &rest[start..]))?;
        let name = after[..end].trim();
        let value = vars
            .get(name)
            .ok_or_else(|| format!("unknown variable {{{{{name}}}}}"))?;
        out.push_str(value);
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substitution() {
        let mut v = BTreeMap::new();
        v.insert("a", "1".to_string());
        assert_eq!(substitute("x {{a}} y {{ a }}", &v).unwrap(), "x 1 y 1");
        assert!(substitute("{{b}}", &v).unwrap_err().contains("unknown"));
        assert!(substitute("{{a", &v).unwrap_err().contains("unclosed"));
    }
}
