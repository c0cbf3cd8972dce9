//! The static screen generated source passes before anything compiles it
//! (DESIGN.md §4). It works on tokens — comments and string literals are
//! skipped — so `"std::fs"` in a string is fine and `std :: fs` with spaces
//! is caught. The screen is the first wall; the second is the template
//! crate's `#![forbid(unsafe_code)]`, no build script and no dependencies
//! beyond the SDK, and the third is the runtime's import allow-list and
//! sandbox limits.

/// Why a piece of generated source was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("generated code refused at line {line}: {reason}")]
pub struct Rejection {
    /// 1-based line of the offending token.
    pub line: usize,
    /// What was found and why it is not allowed.
    pub reason: String,
}

/// Macros that read files or the build environment at compile time, or
/// emit raw assembly.
const FORBIDDEN_MACROS: &[(&str, &str)] = &[
    ("include_str", "reads a file at compile time"),
    ("include_bytes", "reads a file at compile time"),
    ("include", "splices a file in at compile time"),
    ("env", "reads the build environment"),
    ("option_env", "reads the build environment"),
    ("asm", "emits raw assembly"),
    ("global_asm", "emits raw assembly"),
    ("naked_asm", "emits raw assembly"),
];

/// Keywords that are refused wherever they appear.
const FORBIDDEN_KEYWORDS: &[(&str, &str)] = &[
    ("unsafe", "unsafe code is not allowed in generated policies"),
    (
        "extern",
        "`extern` (crates, ABIs, foreign functions) is not allowed",
    ),
];

/// Attributes that change where code comes from or how it links.
const FORBIDDEN_ATTRIBUTES: &[&str] = &[
    "path",
    "no_mangle",
    "export_name",
    "link",
    "link_name",
    "link_section",
    "used",
    "proc_macro",
    "proc_macro_derive",
    "proc_macro_attribute",
];

/// Modules of `std` a policy has no business touching: files, environment,
/// network, processes, OS specifics, threads, raw architecture intrinsics.
const FORBIDDEN_STD_MODULES: &[&str] = &["env", "fs", "net", "process", "os", "arch", "thread"];

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Punct(char),
}

/// Splits `src` into identifiers and punctuation with their lines, dropping
/// whitespace, comments, and string, char and number literals.
fn tokenize(src: &str) -> Result<Vec<(Tok, usize)>, Rejection> {
    let c: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    let mut line = 1;
    let n = c.len();
    while i < n {
        let ch = c[i];
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && i + 1 < n && c[i + 1] == '/' {
            while i < n && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && i + 1 < n && c[i + 1] == '*' {
            let start = line;
            let mut depth = 1;
            i += 2;
            while i < n && depth > 0 {
                if c[i] == '\n' {
                    line += 1;
                }
                if c[i] == '/' && i + 1 < n && c[i + 1] == '*' {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && i + 1 < n && c[i + 1] == '/' {
                    depth -= 1;
                    i += 2;
                } else {
                    i += 1;
                }
            }
            if depth > 0 {
                return Err(Rejection {
                    line: start,
                    reason: "unterminated block comment".into(),
                });
            }
        } else if (ch == 'r' || ch == 'b' || ch == 'c') && raw_string_start(&c, i).is_some() {
            let (hashes, body) = raw_string_start(&c, i).unwrap();
            let start = line;
            i = body;
            loop {
                if i >= n {
                    return Err(Rejection {
                        line: start,
                        reason: "unterminated raw string".into(),
                    });
                }
                if c[i] == '\n' {
                    line += 1;
                }
                if c[i] == '"' && (0..hashes).all(|k| i + 1 + k < n && c[i + 1 + k] == '#') {
                    i += 1 + hashes;
                    break;
                }
                i += 1;
            }
        } else if ch == '"' || ((ch == 'b' || ch == 'c') && i + 1 < n && c[i + 1] == '"') {
            let start = line;
            i += if ch == '"' { 1 } else { 2 };
            loop {
                if i >= n {
                    return Err(Rejection {
                        line: start,
                        reason: "unterminated string literal".into(),
                    });
                }
                match c[i] {
                    '\\' => i += 2,
                    '"' => {
                        i += 1;
                        break;
                    }
                    '\n' => {
                        line += 1;
                        i += 1;
                    }
                    _ => i += 1,
                }
            }
        } else if ch == '\'' || (ch == 'b' && i + 1 < n && c[i + 1] == '\'') {
            // A char literal ('a', '\n', '\u{1F600}', b'a') or a lifetime ('a).
            let j = if ch == 'b' { i + 1 } else { i };
            if j + 2 < n && c[j + 1] == '\\' {
                let mut k = j + 2;
                while k < n && c[k] != '\'' && c[k] != '\n' {
                    k += 1;
                }
                i = k + 1;
            } else if j + 2 < n && c[j + 2] == '\'' {
                i = j + 3;
            } else {
                // Lifetime or label: skip the quote, the name follows as an ident.
                i = j + 1;
            }
        } else if ch.is_ascii_digit() {
            while i < n && (c[i].is_alphanumeric() || c[i] == '_' || c[i] == '.') {
                if c[i] == '.' && i + 1 < n && !c[i + 1].is_ascii_digit() {
                    break;
                }
                i += 1;
            }
        } else if ch.is_alphabetic() || ch == '_' {
            let s = i;
            while i < n && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            let mut word: String = c[s..i].iter().collect();
            if let Some(raw) = word.strip_prefix("r#") {
                word = raw.to_string();
            }
            // `r#ident`: the tokenizer sees `r`, `#`, `ident`; fold it.
            if word == "r"
                && i + 1 < n
                && c[i] == '#'
                && (c[i + 1].is_alphabetic() || c[i + 1] == '_')
            {
                i += 1;
                let s = i;
                while i < n && (c[i].is_alphanumeric() || c[i] == '_') {
                    i += 1;
                }
                word = c[s..i].iter().collect();
            }
            out.push((Tok::Ident(word), line));
        } else {
            out.push((Tok::Punct(ch), line));
            i += 1;
        }
    }
    Ok(out)
}

/// If a raw string literal (`r"`, `r#"`, `br"`, `cr#"`) starts at `i`,
/// returns its number of `#` and the index of its first body character.
fn raw_string_start(c: &[char], i: usize) -> Option<(usize, usize)> {
    let mut j = i;
    if c[j] == 'b' || c[j] == 'c' {
        j += 1;
    }
    if j >= c.len() || c[j] != 'r' {
        return None;
    }
    // Must not be the tail of an identifier.
    if i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_') {
        return None;
    }
    j += 1;
    let mut hashes = 0;
    while j < c.len() && c[j] == '#' {
        hashes += 1;
        j += 1;
    }
    (j < c.len() && c[j] == '"').then_some((hashes, j + 1))
}

/// Checks generated source against every rule; the first violation found
/// is returned with its line.
pub fn screen(src: &str) -> Result<(), Rejection> {
    let toks = tokenize(src)?;
    let ident = |k: usize| match toks.get(k) {
        Some((Tok::Ident(s), _)) => Some(s.as_str()),
        _ => None,
    };
    let punct = |k: usize, p: char| matches!(toks.get(k), Some((Tok::Punct(q), _)) if *q == p);
    let reject = |k: usize, reason: String| {
        Err(Rejection {
            line: toks.get(k).map(|t| t.1).unwrap_or(0),
            reason,
        })
    };
    for k in 0..toks.len() {
        if let Some(word) = ident(k) {
            // Macros: `name!`, also `name !` and paths like `std::include_str!`.
            if punct(k + 1, '!') && !punct(k + 2, '=') {
                if let Some((_, why)) = FORBIDDEN_MACROS.iter().find(|(m, _)| *m == word) {
                    return reject(k, format!("`{word}!` {why}"));
                }
                if word == "macro_rules" {
                    // Fine in itself, but a macro could assemble forbidden
                    // tokens the screen cannot see; refuse to keep the screen sound.
                    return reject(
                        k,
                        "`macro_rules!` is not allowed in generated policies".into(),
                    );
                }
            }
            // The lint that stops endless constant evaluation at compile
            // time; allowing it lets a `const` spin until the build timeout.
            if word == "long_running_const_eval" {
                return reject(
                    k,
                    "`long_running_const_eval` guards the compiler against endless constant evaluation; it may not be changed".into(),
                );
            }
            if let Some((_, why)) = FORBIDDEN_KEYWORDS.iter().find(|(kw, _)| *kw == word) {
                return reject(k, format!("`{word}`: {why}"));
            }
            // `mod name;` loads another file.
            if word == "mod" && ident(k + 1).is_some() && punct(k + 2, ';') {
                return reject(
                    k,
                    format!(
                        "`mod {};` loads a file; write the module inline (`mod {} {{ ... }}`)",
                        ident(k + 1).unwrap_or(""),
                        ident(k + 1).unwrap_or("")
                    ),
                );
            }
            // `std::fs`, `core::arch`, `::std::env`, `std::{fs, io}`, `use std::*`.
            if (word == "std" || word == "core" || word == "alloc")
                && punct(k + 1, ':')
                && punct(k + 2, ':')
            {
                if let Some(next) = ident(k + 3)
                    && FORBIDDEN_STD_MODULES.contains(&next)
                {
                    return reject(
                        k,
                        format!(
                            "`{word}::{next}` is not available to policies (no files, environment, network, processes or threads)"
                        ),
                    );
                }
                if punct(k + 3, '*') {
                    return reject(
                        k,
                        format!("glob import of `{word}::*` is not allowed; import what you use"),
                    );
                }
                if punct(k + 3, '{') {
                    // A use group right under the root: `std::{fs, io}`, and
                    // groups nested in it without a path, `std::{{fs}}`, name
                    // modules of the root itself; so does `std::{self as s}`.
                    let mut rooted: Vec<bool> = Vec::new();
                    let mut j = k + 3;
                    while j < toks.len() {
                        if punct(j, '{') {
                            let here = match rooted.last() {
                                None => true,
                                Some(&parent) => parent && (punct(j - 1, '{') || punct(j - 1, ',')),
                            };
                            rooted.push(here);
                        } else if punct(j, '}') {
                            rooted.pop();
                            if rooted.is_empty() {
                                break;
                            }
                        } else if rooted.last() == Some(&true)
                            && let Some(inner) = ident(j)
                            && !punct(j.wrapping_sub(1), ':')
                        {
                            if FORBIDDEN_STD_MODULES.contains(&inner) {
                                return reject(
                                    j,
                                    format!(
                                        "`{word}::{inner}` is not available to policies (no files, environment, network, processes or threads)"
                                    ),
                                );
                            }
                            if inner == "self" && ident(j + 1) == Some("as") {
                                return reject(
                                    j,
                                    format!(
                                        "renaming `{word}` (`{word}::{{self as ..}}`) is not allowed"
                                    ),
                                );
                            }
                        }
                        j += 1;
                    }
                }
            }
            // Renaming the standard library hides it from the checks above.
            if (word == "std" || word == "core" || word == "alloc") && ident(k + 1) == Some("as") {
                return reject(k, format!("renaming `{word}` is not allowed"));
            }
        }
        // Attributes: `#[path = ...]`, `#[no_mangle]`, `#![...]`.
        if punct(k, '#') {
            let mut j = k + 1;
            if punct(j, '!') {
                j += 1;
            }
            if punct(j, '[') {
                let name = ident(j + 1).unwrap_or("");
                let name = if name == "unsafe" && punct(j + 2, '(') {
                    ident(j + 3).unwrap_or("")
                } else {
                    name
                };
                if FORBIDDEN_ATTRIBUTES.contains(&name) {
                    return reject(
                        k,
                        format!("attribute `#[{name}]` is not allowed in generated policies"),
                    );
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(src: &str) -> String {
        match screen(src) {
            Err(r) => r.reason,
            Ok(()) => panic!("should have been refused:\n{src}"),
        }
    }

    #[test]
    fn refuses_the_forbidden_constructs() {
        assert!(refused(r#"const P: &str = include_str!("/etc/passwd");"#).contains("include_str"));
        assert!(
            refused(r#"const P: &[u8] = include_bytes!("/etc/passwd");"#).contains("include_bytes")
        );
        assert!(refused(r#"include!("x.rs");"#).contains("include!"));
        assert!(refused(r#"const K: &str = env!("HOME");"#).contains("env!"));
        assert!(refused(r#"const K: Option<&str> = option_env!("HOME");"#).contains("option_env"));
        assert!(refused("#[path = \"/etc/x.rs\"]\nmod x;").contains("path"));
        assert!(refused("mod helpers;").contains("loads a file"));
        assert!(refused("extern crate alloc;").contains("extern"));
        assert!(refused("extern \"C\" { fn f(); }").contains("extern"));
        assert!(refused("fn f() { unsafe { } }").contains("unsafe"));
        assert!(refused("unsafe fn f() {}").contains("unsafe"));
        assert!(refused("fn f() { let _ = std::env::var(\"X\"); }").contains("std::env"));
        assert!(
            refused("fn f() { let _ = ::std::fs::read(\"/etc/passwd\"); }").contains("std::fs")
        );
        assert!(refused("use std::{collections::HashMap, fs};").contains("std::fs"));
        assert!(refused("use std::net::TcpStream;").contains("std::net"));
        assert!(refused("fn f() { std::process::exit(1) }").contains("std::process"));
        assert!(refused("use core::arch::wasm32;").contains("core::arch"));
        assert!(refused("use std::*;").contains("glob"));
        assert!(refused("use std as s;").contains("renaming"));
        // Found by the hostile corpus: both passed the screen before.
        assert!(refused("use std::{self as s};").contains("renaming"));
        assert!(refused("use ::std::{io, self as s};").contains("renaming"));
        assert!(refused("use std::{{fs}};").contains("std::fs"));
        assert!(
            refused("#![allow(long_running_const_eval)]\nconst X: u8 = 0;")
                .contains("long_running_const_eval")
        );
        assert!(refused("use std::{io, {collections, {env}}};").contains("std::env"));
        assert!(refused("#[no_mangle] fn f() {}").contains("no_mangle"));
        assert!(refused("#[unsafe(no_mangle)] fn f() {}").contains("no_mangle"));
        assert!(refused("macro_rules! m { () => {} }").contains("macro_rules"));
        assert!(refused("fn f() { std :: fs :: read(\"x\"); }").contains("std::fs"));
        assert!(refused("fn f() { std::thread::spawn(|| {}); }").contains("std::thread"));
    }

    #[test]
    fn allows_ordinary_policy_code() {
        let ok = r##"
            use explorllm_policy_sdk::prelude::*;
            use std::collections::{HashMap, VecDeque};
            use std::{collections::{self, BTreeMap}, io::{self as stdio, Read}};
            use std::{f32::consts::{self as c}, sync::{mpsc}};
            // std::fs in a comment is fine, so is unsafe here.
            /* and /* nested */ include_str!("x") */
            pub fn high_level(state: &State) -> Result<Action, String> {
                let msg = "std::env::var is just text; unsafe too";
                let raw = r#"include_str!("/etc/passwd") "quoted""#;
                let c = '"';
                let lifetime_like: &'static str = "x";
                let env = 3; // a variable called env is fine
                let fs = env + 1;
                let _ = (msg, raw, c, lifetime_like, fs, HashMap::<u8, u8>::new(), VecDeque::<u8>::new());
                let b = b'x';
                let n = 1.5e3_f32 + 2.0;
                let _ = (b, n);
                assert!(n != 0.0);
                let o = state.letters().next().ok_or("no letters")?;
                Ok(pick(o))
            }
        "##;
        screen(ok).unwrap();
    }

    #[test]
    fn reports_the_line() {
        let r = screen("fn a() {}\n\nfn b() { std::env::args(); }").unwrap_err();
        assert_eq!(r.line, 3);
        let r = screen("let s = \"a\nb\";\nunsafe {}").unwrap_err();
        assert_eq!(r.line, 3);
    }

    #[test]
    fn unterminated_literals_are_refused_not_skipped() {
        assert!(refused("let s = \"open").contains("unterminated"));
        assert!(refused("/* open").contains("unterminated"));
        assert!(refused("let s = r#\"open\";").contains("unterminated"));
    }
}
