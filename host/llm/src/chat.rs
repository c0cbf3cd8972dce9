//! The chat request as this crate sees it, independent of transport: what
//! is sent to a model, and the canonical form that names it in a cassette.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Who speaks a message (OpenAI chat roles).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Instructions that frame the whole conversation.
    System,
    /// The prompt side.
    User,
    /// The model side (few-shot answers, earlier turns in a repair round).
    Assistant,
}

/// One piece of a message: text or a PNG image.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Part {
    /// Plain text.
    Text {
        /// The text.
        text: String,
    },
    /// A PNG image, sent to the server as a `data:image/png;base64,` URL.
    Image {
        /// A short name for people reading cassettes, e.g. `crop-letter-O.png`.
        name: String,
        /// The encoded PNG file.
        #[serde(with = "png_bytes")]
        png: Vec<u8>,
    },
}

/// One chat message.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Message {
    /// Who speaks.
    pub role: Role,
    /// Text and images, in order.
    pub parts: Vec<Part>,
}

impl Message {
    /// A message made of one text part.
    pub fn text(role: Role, text: impl Into<String>) -> Self {
        Message {
            role,
            parts: vec![Part::Text { text: text.into() }],
        }
    }
}

/// Which prompt template produced a request, so that a template edit changes
/// every key made from it (and a stale cassette misses loudly).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TemplateId {
    /// Template name, e.g. `high-level`.
    pub name: String,
    /// Template version, e.g. `1`.
    pub version: u32,
}

/// A complete chat-completion request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChatRequest {
    /// Model name as the server knows it.
    pub model: String,
    /// The conversation.
    pub messages: Vec<Message>,
    /// Sampling temperature.
    pub temperature: f32,
    /// Sampling seed; candidates differ by seed. Servers that ignore seeds
    /// still produce varied candidates at a non-zero temperature.
    pub seed: u64,
    /// Upper bound on the completion's length, in tokens.
    pub max_tokens: u32,
    /// The template this request was made from.
    pub template: TemplateId,
}

/// The canonical form of a request: every field that changes the answer, in
/// a fixed order, with images replaced by the SHA-256 of their bytes.
#[derive(Serialize)]
struct Canonical<'a> {
    model: &'a str,
    messages: Vec<CanonicalMessage<'a>>,
    /// Fixed-precision text, so that float formatting cannot change a key.
    temperature: String,
    seed: u64,
    max_tokens: u32,
    template: &'a str,
    template_version: u32,
}

#[derive(Serialize)]
struct CanonicalMessage<'a> {
    role: Role,
    parts: Vec<CanonicalPart<'a>>,
}

#[derive(Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum CanonicalPart<'a> {
    Text { text: &'a str },
    Image { sha256: String },
}

impl ChatRequest {
    /// The canonical JSON text of this request (see [`ChatRequest::key`]).
    pub fn canonical_json(&self) -> String {
        let canonical = Canonical {
            model: &self.model,
            messages: self
                .messages
                .iter()
                .map(|m| CanonicalMessage {
                    role: m.role,
                    parts: m
                        .parts
                        .iter()
                        .map(|p| match p {
                            Part::Text { text } => CanonicalPart::Text { text },
                            Part::Image { png, .. } => CanonicalPart::Image {
                                sha256: hex::encode(Sha256::digest(png)),
                            },
                        })
                        .collect(),
                })
                .collect(),
            temperature: format!("{:.4}", self.temperature),
            seed: self.seed,
            max_tokens: self.max_tokens,
            template: &self.template.name,
            template_version: self.template.version,
        };
        serde_json::to_string(&canonical).expect("the canonical form always serialises")
    }

    /// The cassette key of this request: hex SHA-256 of its canonical JSON.
    pub fn key(&self) -> String {
        hex::encode(Sha256::digest(self.canonical_json().as_bytes()))
    }
}

/// What a model answered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Completion {
    /// The assistant message's text.
    pub text: String,
    /// The model that answered, as the server reports it.
    pub model: String,
    /// Where the answer came from: `live`, `cassette`.
    pub source: String,
}

mod png_bytes {
    //! PNG bytes as base64 text inside JSON.
    use base64::Engine;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(bytes: &[u8], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&base64::engine::general_purpose::STANDARD.encode(bytes))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u8>, D::Error> {
        let text = String::deserialize(d)?;
        base64::engine::general_purpose::STANDARD
            .decode(text.as_bytes())
            .map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request() -> ChatRequest {
        ChatRequest {
            model: "m".into(),
            messages: vec![
                Message::text(Role::System, "sys"),
                Message {
                    role: Role::User,
                    parts: vec![
                        Part::Text { text: "hi".into() },
                        Part::Image {
                            name: "a.png".into(),
                            png: vec![1, 2, 3],
                        },
                    ],
                },
            ],
            temperature: 0.7,
            seed: 3,
            max_tokens: 512,
            template: TemplateId {
                name: "high-level".into(),
                version: 1,
            },
        }
    }

    #[test]
    fn key_is_stable_and_sensitive_to_every_field() {
        let base = request();
        assert_eq!(base.key(), request().key());
        assert_eq!(base.key().len(), 64);
        let mut variants = Vec::new();
        let mut r = request();
        r.model = "n".into();
        variants.push(r);
        let mut r = request();
        r.seed = 4;
        variants.push(r);
        let mut r = request();
        r.temperature = 0.8;
        variants.push(r);
        let mut r = request();
        r.max_tokens = 513;
        variants.push(r);
        let mut r = request();
        r.template.version = 2;
        variants.push(r);
        let mut r = request();
        r.messages[1].parts[1] = Part::Image {
            name: "a.png".into(),
            png: vec![1, 2, 4],
        };
        variants.push(r);
        let mut r = request();
        r.messages[0] = Message::text(Role::System, "sys!");
        variants.push(r);
        for v in variants {
            assert_ne!(v.key(), base.key(), "{}", v.canonical_json());
        }
        // The image's display name does not change what the model sees.
        let mut r = request();
        r.messages[1].parts[1] = Part::Image {
            name: "b.png".into(),
            png: vec![1, 2, 3],
        };
        assert_eq!(r.key(), base.key());
    }

    #[test]
    fn request_round_trips_through_json() {
        let r = request();
        let text = serde_json::to_string(&r).unwrap();
        let back: ChatRequest = serde_json::from_str(&text).unwrap();
        assert_eq!(back, r);
    }
}
