//! Pulling the Rust source out of a model's answer.

/// The Rust code in `answer`: every fenced block tagged `rust` or `rs`,
/// joined in order; failing that, every untagged fenced block; failing
/// that, the whole answer when it looks like Rust (has `fn `). `None` when
/// there is no code at all.
pub fn extract_code(answer: &str) -> Option<String> {
    let mut tagged = Vec::new();
    let mut untagged = Vec::new();
    let mut lines = answer.lines();
    while let Some(line) = lines.next() {
        let trimmed = line.trim_start();
        let Some(info) = trimmed.strip_prefix("```") else {
            continue;
        };
        let tag = info.trim().to_ascii_lowercase();
        let mut body = Vec::new();
        let mut closed = false;
        for inner in lines.by_ref() {
            if inner.trim_start().starts_with("```") {
                closed = true;
                break;
            }
            body.push(inner);
        }
        let text = body.join("\n");
        if tag == "rust" || tag == "rs" || tag.starts_with("rust,") {
            tagged.push(text);
        } else if tag.is_empty() {
            untagged.push(text);
        }
        if !closed {
            break;
        }
    }
    let pick = if !tagged.is_empty() { tagged } else { untagged };
    if !pick.is_empty() {
        let code = pick.join("\n\n");
        return (!code.trim().is_empty()).then_some(code);
    }
    answer.contains("fn ").then(|| answer.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takes_rust_blocks_over_others() {
        let a = "Here you go:\n```toml\n[dependencies]\nregex = \"1\"\n```\n```rust\nfn a() {}\n```\ntext\n```rs\nfn b() {}\n```\n";
        assert_eq!(extract_code(a).unwrap(), "fn a() {}\n\nfn b() {}");
    }

    #[test]
    fn falls_back_to_untagged_then_raw() {
        assert_eq!(extract_code("```\nfn a() {}\n```").unwrap(), "fn a() {}");
        assert_eq!(extract_code("fn a() {}").unwrap(), "fn a() {}");
        assert!(extract_code("I cannot help with that.").is_none());
        assert!(extract_code("```rust\n\n```").is_none());
    }

    #[test]
    fn unclosed_fence_keeps_its_body() {
        assert_eq!(extract_code("```rust\nfn a() {}\n").unwrap(), "fn a() {}");
    }
}
