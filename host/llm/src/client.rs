//! A blocking client for OpenAI-compatible chat completions (OpenAI, vLLM,
//! Ollama, llama.cpp server): `POST {base_url}/chat/completions`.
//!
//! Transient failures (HTTP 429, any 5xx, timeouts, refused or dropped
//! connections) are retried with exponential backoff; a `Retry-After`
//! header given in seconds replaces the computed delay (capped by
//! [`ClientConfig::max_backoff`]). Anything else fails at once with an error
//! that says what the server said.

use std::sync::Arc;
use std::time::Duration;

use base64::Engine;
use serde_json::{Value, json};

use crate::chat::{ChatRequest, Completion, Part};

/// Default base URL when neither the config nor `OPENAI_BASE_URL` names one.
pub const DEFAULT_BASE_URL: &str = "https://api.openai.com/v1";

/// How to reach the model server.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientConfig {
    /// Base URL up to and including the API version, e.g.
    /// `http://127.0.0.1:8000/v1`; `/chat/completions` is appended.
    pub base_url: String,
    /// Bearer token; `None` sends no `Authorization` header (local servers).
    pub api_key: Option<String>,
    /// Whole-request timeout (connect, send, wait, read). Default 120 s: a
    /// vision request to a hosted model can take a minute.
    pub timeout: Duration,
    /// Retries after the first attempt for transient failures. Default 4.
    pub max_retries: u32,
    /// Delay before the first retry, doubled each time. Default 1 s.
    pub initial_backoff: Duration,
    /// Cap on any one delay, including one asked for by `Retry-After`. Default 60 s.
    pub max_backoff: Duration,
}

impl Default for ClientConfig {
    fn default() -> Self {
        ClientConfig {
            base_url: DEFAULT_BASE_URL.to_string(),
            api_key: None,
            timeout: Duration::from_secs(120),
            max_retries: 4,
            initial_backoff: Duration::from_secs(1),
            max_backoff: Duration::from_secs(60),
        }
    }
}

impl ClientConfig {
    /// Defaults, with `base_url` and `api_key` taken from `OPENAI_BASE_URL`
    /// and `OPENAI_API_KEY` when they are set and not empty.
    pub fn from_env() -> Self {
        let mut cfg = ClientConfig::default();
        if let Some(url) = std::env::var("OPENAI_BASE_URL")
            .ok()
            .filter(|s| !s.trim().is_empty())
        {
            cfg.base_url = url.trim().to_string();
        }
        cfg.api_key = std::env::var("OPENAI_API_KEY")
            .ok()
            .filter(|s| !s.trim().is_empty());
        cfg
    }
}

/// Why a chat request failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The server answered with an HTTP error that is not worth retrying.
    #[error("the LLM server at {url} answered HTTP {status}: {body}")]
    Status {
        /// Request URL.
        url: String,
        /// HTTP status code.
        status: u16,
        /// The start of the response body.
        body: String,
    },
    /// Transient failures persisted through every retry.
    #[error(
        "the LLM server at {url} still failed after {attempts} attempts (last: {last}); \
         check that the server is up, or raise max_retries"
    )]
    RetriesExhausted {
        /// Request URL.
        url: String,
        /// Attempts made.
        attempts: u32,
        /// The last failure.
        last: String,
    },
    /// The server's answer is not an OpenAI chat completion.
    #[error("the LLM server at {url} sent a malformed answer ({detail}); body starts: {body}")]
    Malformed {
        /// Request URL.
        url: String,
        /// What was wrong.
        detail: String,
        /// The start of the body.
        body: String,
    },
    /// The configuration cannot work.
    #[error("LLM client configuration: {0}")]
    Config(String),
}

/// One attempt's transient failure, kept for the retry loop.
enum Attempt {
    Done(Completion),
    Retry {
        reason: String,
        wait: Option<Duration>,
    },
}

/// A blocking OpenAI-compatible chat client.
pub struct ChatClient {
    cfg: ClientConfig,
    agent: ureq::Agent,
}

impl std::fmt::Debug for ChatClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ChatClient")
            .field("base_url", &self.cfg.base_url)
            .field("api_key", &self.cfg.api_key.as_ref().map(|_| "<set>"))
            .finish()
    }
}

impl ChatClient {
    /// A client for `cfg`. Fails when the base URL is not `http(s)://`.
    pub fn new(cfg: ClientConfig) -> Result<Self, ClientError> {
        let url = cfg.base_url.trim();
        if !(url.starts_with("http://") || url.starts_with("https://")) {
            return Err(ClientError::Config(format!(
                "base URL {url:?} must start with http:// or https:// (set OPENAI_BASE_URL or the config's base_url)"
            )));
        }
        // rustls with `ring` rather than aws-lc-rs: no C build beyond `cc`.
        // rustls 0.23.48 deprecates ring's provider for lacking post-quantum
        // key exchange; for an API client over TLS 1.3 that is acceptable.
        #[allow(deprecated)]
        let provider = rustls::crypto::ring::default_provider();
        let tls = ureq::tls::TlsConfig::builder()
            .provider(ureq::tls::TlsProvider::Rustls)
            .unversioned_rustls_crypto_provider(Arc::new(provider))
            .build();
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .timeout_global(Some(cfg.timeout))
            .http_status_as_error(false)
            .tls_config(tls)
            .build()
            .into();
        Ok(ChatClient { cfg, agent })
    }

    /// The configuration in use.
    pub fn config(&self) -> &ClientConfig {
        &self.cfg
    }

    /// The full URL requests go to.
    pub fn url(&self) -> String {
        format!(
            "{}/chat/completions",
            self.cfg.base_url.trim().trim_end_matches('/')
        )
    }

    /// Sends `req` and returns the first choice's text, retrying transient failures.
    pub fn complete(&self, req: &ChatRequest) -> Result<Completion, ClientError> {
        let url = self.url();
        let body = request_body(req).to_string();
        let mut delay = self.cfg.initial_backoff;
        let attempts = self.cfg.max_retries + 1;
        let mut last = String::new();
        for attempt in 1..=attempts {
            match self.attempt(&url, &body)? {
                Attempt::Done(c) => return Ok(c),
                Attempt::Retry { reason, wait } => {
                    last = reason;
                    if attempt == attempts {
                        break;
                    }
                    let pause = wait.unwrap_or(delay).min(self.cfg.max_backoff);
                    std::thread::sleep(pause);
                    delay = (delay * 2).min(self.cfg.max_backoff);
                }
            }
        }
        Err(ClientError::RetriesExhausted {
            url,
            attempts,
            last,
        })
    }

    fn attempt(&self, url: &str, body: &str) -> Result<Attempt, ClientError> {
        let mut request = self
            .agent
            .post(url)
            .header("Content-Type", "application/json");
        if let Some(key) = &self.cfg.api_key {
            request = request.header("Authorization", format!("Bearer {key}"));
        }
        let mut response = match request.send(body.as_bytes()) {
            Ok(r) => r,
            Err(ureq::Error::Timeout(t)) => {
                return Ok(Attempt::Retry {
                    reason: format!(
                        "timed out ({t}) after {:.1} s",
                        self.cfg.timeout.as_secs_f32()
                    ),
                    wait: None,
                });
            }
            Err(e @ (ureq::Error::Io(_) | ureq::Error::ConnectionFailed)) => {
                return Ok(Attempt::Retry {
                    reason: format!("connection failed: {e}"),
                    wait: None,
                });
            }
            Err(e) => {
                return Err(ClientError::Config(format!(
                    "request to {url} could not be made: {e}"
                )));
            }
        };
        let status = response.status().as_u16();
        let retry_after = response
            .headers()
            .get("retry-after")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map(Duration::from_secs_f64);
        let text = match response.body_mut().read_to_string() {
            Ok(t) => t,
            Err(ureq::Error::Timeout(t)) => {
                return Ok(Attempt::Retry {
                    reason: format!("timed out ({t}) reading the answer"),
                    wait: None,
                });
            }
            Err(e) => {
                return Ok(Attempt::Retry {
                    reason: format!("reading the answer failed: {e}"),
                    wait: None,
                });
            }
        };
        if status == 429 || (500..600).contains(&status) {
            return Ok(Attempt::Retry {
                reason: format!("HTTP {status}: {}", snippet(&text)),
                wait: retry_after,
            });
        }
        if !(200..300).contains(&status) {
            return Err(ClientError::Status {
                url: url.to_string(),
                status,
                body: snippet(&text),
            });
        }
        parse_completion(url, &text).map(Attempt::Done)
    }
}

/// The JSON body of a chat-completions request. A message made only of text
/// is sent as a plain string (older local servers accept nothing else);
/// images go as `image_url` parts with `data:` URLs.
pub fn request_body(req: &ChatRequest) -> Value {
    let messages: Vec<Value> = req
        .messages
        .iter()
        .map(|m| {
            let only_text = m.parts.iter().all(|p| matches!(p, Part::Text { .. }));
            let content = if only_text {
                let text: Vec<&str> = m
                    .parts
                    .iter()
                    .map(|p| match p {
                        Part::Text { text } => text.as_str(),
                        Part::Image { .. } => "",
                    })
                    .collect();
                Value::String(text.join("\n"))
            } else {
                Value::Array(
                    m.parts
                        .iter()
                        .map(|p| match p {
                            Part::Text { text } => json!({"type": "text", "text": text}),
                            Part::Image { png, .. } => json!({
                                "type": "image_url",
                                "image_url": {"url": format!(
                                    "data:image/png;base64,{}",
                                    base64::engine::general_purpose::STANDARD.encode(png)
                                )}
                            }),
                        })
                        .collect(),
                )
            };
            json!({"role": m.role, "content": content})
        })
        .collect();
    json!({
        "model": req.model,
        "messages": messages,
        "temperature": req.temperature,
        "seed": req.seed,
        "max_tokens": req.max_tokens,
    })
}

/// Reads `choices[0].message.content` (and `model`) from a completion body.
fn parse_completion(url: &str, text: &str) -> Result<Completion, ClientError> {
    let malformed = |detail: &str| ClientError::Malformed {
        url: url.to_string(),
        detail: detail.to_string(),
        body: snippet(text),
    };
    let value: Value =
        serde_json::from_str(text).map_err(|e| malformed(&format!("not JSON: {e}")))?;
    let content = value
        .get("choices")
        .and_then(|c| c.get(0))
        .and_then(|c| c.get("message"))
        .and_then(|m| m.get("content"))
        .ok_or_else(|| malformed("no choices[0].message.content"))?;
    let text_out = match content {
        Value::String(s) => s.clone(),
        // Some servers answer with a list of content parts.
        Value::Array(parts) => parts
            .iter()
            .filter_map(|p| p.get("text").and_then(Value::as_str))
            .collect::<Vec<_>>()
            .join(""),
        _ => return Err(malformed("choices[0].message.content is not text")),
    };
    let model = value
        .get("model")
        .and_then(Value::as_str)
        .unwrap_or("unknown")
        .to_string();
    Ok(Completion {
        text: text_out,
        model,
        source: "live".to_string(),
    })
}

/// The first 300 characters of a body, on one line.
fn snippet(text: &str) -> String {
    let one_line: String = text
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    let mut out: String = one_line.chars().take(300).collect();
    if one_line.chars().count() > 300 {
        out.push('…');
    }
    out
}
