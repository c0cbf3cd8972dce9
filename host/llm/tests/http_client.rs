//! The chat client against a real HTTP server on 127.0.0.1 that each test
//! starts: success, 429 with Retry-After, 5xx, timeouts, malformed bodies.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use explorllm_llm::chat::{ChatRequest, Message, Part, Role, TemplateId};
use explorllm_llm::client::{ChatClient, ClientConfig, ClientError};

/// One scripted answer of the test server.
#[derive(Clone)]
struct Reply {
    status: u16,
    headers: Vec<(&'static str, String)>,
    body: String,
    delay: Duration,
}

fn ok(text: &str) -> Reply {
    Reply {
        status: 200,
        headers: vec![],
        body: serde_json::json!({
            "model": "test-model",
            "choices": [{"index": 0, "message": {"role": "assistant", "content": text}}]
        })
        .to_string(),
        delay: Duration::ZERO,
    }
}

fn status(code: u16, body: &str) -> Reply {
    Reply {
        status: code,
        headers: vec![],
        body: body.to_string(),
        delay: Duration::ZERO,
    }
}

/// What the server saw of one request.
#[derive(Debug, Clone)]
struct Seen {
    head: String,
    body: String,
}

/// Reads one request from `stream`, logs it, and writes `reply`.
fn answer(mut stream: std::net::TcpStream, reply: Reply, log: Arc<Mutex<Vec<Seen>>>) {
    let mut reader = BufReader::new(stream.try_clone().unwrap());
    let mut head = String::new();
    let mut length = 0usize;
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).unwrap_or(0) == 0 {
            break;
        }
        if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
            length = v.trim().parse().unwrap_or(0);
        }
        let end = line == "\r\n";
        head.push_str(&line);
        if end {
            break;
        }
    }
    let mut body = vec![0u8; length];
    let _ = reader.read_exact(&mut body);
    log.lock().unwrap().push(Seen {
        head,
        body: String::from_utf8_lossy(&body).into_owned(),
    });
    std::thread::sleep(reply.delay);
    let mut out = format!(
        "HTTP/1.1 {} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n",
        reply.status,
        reply.body.len()
    );
    for (k, v) in &reply.headers {
        out.push_str(&format!("{k}: {v}\r\n"));
    }
    out.push_str("\r\n");
    out.push_str(&reply.body);
    let _ = stream.write_all(out.as_bytes());
    let _ = stream.flush();
}

/// Starts a server that answers the scripted replies in order (the last one
/// repeats) and returns its base URL and the log of requests.
fn serve(replies: Vec<Reply>) -> (String, Arc<Mutex<Vec<Seen>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let log = Arc::new(Mutex::new(Vec::new()));
    let log2 = log.clone();
    std::thread::spawn(move || {
        for (i, stream) in listener.incoming().enumerate() {
            let Ok(stream) = stream else { return };
            let reply = replies[i.min(replies.len() - 1)].clone();
            let log = log2.clone();
            // One thread per connection, so a slow reply does not hold up the next attempt.
            std::thread::spawn(move || answer(stream, reply, log));
        }
    });
    (format!("http://{addr}/v1"), log)
}

fn config(url: &str) -> ClientConfig {
    ClientConfig {
        base_url: url.to_string(),
        api_key: Some("sk-test".into()),
        timeout: Duration::from_secs(5),
        max_retries: 3,
        initial_backoff: Duration::from_millis(10),
        max_backoff: Duration::from_millis(200),
    }
}

fn request() -> ChatRequest {
    ChatRequest {
        model: "test-model".into(),
        messages: vec![
            Message::text(Role::System, "You write Rust."),
            Message {
                role: Role::User,
                parts: vec![
                    Part::Text {
                        text: "Write a pick map.".into(),
                    },
                    Part::Image {
                        name: "crop.png".into(),
                        png: vec![0x89, b'P', b'N', b'G'],
                    },
                ],
            },
        ],
        temperature: 0.5,
        seed: 7,
        max_tokens: 100,
        template: TemplateId {
            name: "t".into(),
            version: 1,
        },
    }
}

#[test]
fn success_sends_openai_shaped_request() {
    let (url, log) = serve(vec![ok("fn x() {}")]);
    let client = ChatClient::new(config(&url)).unwrap();
    let c = client.complete(&request()).unwrap();
    assert_eq!(c.text, "fn x() {}");
    assert_eq!(c.model, "test-model");
    let seen = log.lock().unwrap();
    assert_eq!(seen.len(), 1);
    assert!(seen[0].head.starts_with("POST /v1/chat/completions "));
    assert!(
        seen[0]
            .head
            .to_ascii_lowercase()
            .contains("authorization: bearer sk-test")
    );
    let body: serde_json::Value = serde_json::from_str(&seen[0].body).unwrap();
    assert_eq!(body["model"], "test-model");
    assert_eq!(body["seed"], 7);
    assert_eq!(body["max_tokens"], 100);
    assert_eq!(body["messages"][0]["content"], "You write Rust.");
    assert_eq!(body["messages"][1]["content"][1]["type"], "image_url");
    assert_eq!(
        body["messages"][1]["content"][1]["image_url"]["url"],
        "data:image/png;base64,iVBORw=="
    );
}

#[test]
fn rate_limit_is_retried_honouring_retry_after() {
    let mut limited = status(429, r#"{"error":"slow down"}"#);
    limited.headers.push(("Retry-After", "1".into()));
    let (url, log) = serve(vec![limited, ok("done")]);
    let mut cfg = config(&url);
    cfg.max_backoff = Duration::from_secs(5);
    let client = ChatClient::new(cfg).unwrap();
    let start = Instant::now();
    let c = client.complete(&request()).unwrap();
    let waited = start.elapsed();
    assert_eq!(c.text, "done");
    assert_eq!(log.lock().unwrap().len(), 2);
    assert!(
        waited >= Duration::from_millis(900),
        "waited only {waited:?}"
    );
}

#[test]
fn retry_after_is_capped_by_max_backoff() {
    let mut limited = status(429, "{}");
    limited.headers.push(("Retry-After", "3600".into()));
    let (url, _log) = serve(vec![limited, ok("done")]);
    let client = ChatClient::new(config(&url)).unwrap();
    let start = Instant::now();
    assert_eq!(client.complete(&request()).unwrap().text, "done");
    assert!(start.elapsed() < Duration::from_secs(3));
}

#[test]
fn server_errors_are_retried_then_succeed() {
    let (url, log) = serve(vec![status(500, "boom"), status(503, "busy"), ok("third")]);
    let client = ChatClient::new(config(&url)).unwrap();
    assert_eq!(client.complete(&request()).unwrap().text, "third");
    assert_eq!(log.lock().unwrap().len(), 3);
}

#[test]
fn persistent_server_errors_exhaust_retries() {
    let (url, log) = serve(vec![status(500, "still broken")]);
    let mut cfg = config(&url);
    cfg.max_retries = 2;
    let client = ChatClient::new(cfg).unwrap();
    let err = client.complete(&request()).unwrap_err();
    match &err {
        ClientError::RetriesExhausted { attempts, last, .. } => {
            assert_eq!(*attempts, 3);
            assert!(last.contains("HTTP 500"), "{last}");
            assert!(last.contains("still broken"), "{last}");
        }
        other => panic!("expected RetriesExhausted, got {other:?}"),
    }
    assert_eq!(log.lock().unwrap().len(), 3);
}

#[test]
fn a_slow_server_times_out() {
    let mut slow = ok("late");
    slow.delay = Duration::from_secs(3);
    let (url, log) = serve(vec![slow]);
    let mut cfg = config(&url);
    cfg.timeout = Duration::from_millis(300);
    cfg.max_retries = 1;
    let client = ChatClient::new(cfg).unwrap();
    let start = Instant::now();
    let err = client.complete(&request()).unwrap_err();
    assert!(start.elapsed() < Duration::from_secs(3));
    match &err {
        ClientError::RetriesExhausted { attempts, last, .. } => {
            assert_eq!(*attempts, 2);
            assert!(last.contains("timed out"), "{last}");
        }
        other => panic!("expected a timeout, got {other:?}"),
    }
    assert_eq!(log.lock().unwrap().len(), 2);
}

#[test]
fn malformed_json_is_a_clear_error() {
    let (url, _log) = serve(vec![status(200, "{\"choices\": [oops")]);
    let client = ChatClient::new(config(&url)).unwrap();
    let err = client.complete(&request()).unwrap_err();
    assert!(matches!(err, ClientError::Malformed { .. }), "{err:?}");
    assert!(err.to_string().contains("not JSON"), "{err}");
}

#[test]
fn json_without_choices_is_a_clear_error() {
    let (url, _log) = serve(vec![status(200, r#"{"object":"chat.completion"}"#)]);
    let client = ChatClient::new(config(&url)).unwrap();
    let err = client.complete(&request()).unwrap_err();
    assert!(
        err.to_string().contains("choices[0].message.content"),
        "{err}"
    );
}

#[test]
fn client_errors_fail_at_once() {
    let (url, log) = serve(vec![status(401, r#"{"error":"bad key"}"#)]);
    let client = ChatClient::new(config(&url)).unwrap();
    let err = client.complete(&request()).unwrap_err();
    match &err {
        ClientError::Status { status, body, .. } => {
            assert_eq!(*status, 401);
            assert!(body.contains("bad key"));
        }
        other => panic!("expected Status, got {other:?}"),
    }
    assert_eq!(log.lock().unwrap().len(), 1);
}

#[test]
fn refused_connection_is_retried_then_reported() {
    // Bind and drop a listener so the port is (almost surely) closed.
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut cfg = config(&format!("http://127.0.0.1:{port}/v1"));
    cfg.max_retries = 1;
    let client = ChatClient::new(cfg).unwrap();
    let err = client.complete(&request()).unwrap_err();
    assert!(
        matches!(err, ClientError::RetriesExhausted { attempts: 2, .. }),
        "{err:?}"
    );
}

#[test]
fn bad_base_url_is_refused() {
    let err = ChatClient::new(config("ftp://x")).unwrap_err();
    assert!(err.to_string().contains("http://"), "{err}");
}
