//! Wanted labels such as `"yellow bowl"`, `"letter O"`, `"blue letter V"`.

use alloc::string::String;

use crate::color::{PALETTE, color_index};
use crate::image::VisionError;

/// Whether a label asks for a letter or a bowl.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelKind {
    /// A letter.
    Letter,
    /// A bowl.
    Bowl,
}

/// A parsed wanted label.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WantedLabel {
    /// Index into [`PALETTE`], when the label names a colour.
    pub color: Option<usize>,
    /// Letter or bowl.
    pub kind: LabelKind,
    /// The letter (upper case), when the label names one.
    pub letter: Option<char>,
}

impl WantedLabel {
    /// Parses `[colour] bowl`, `[colour] letter X` (case-insensitive).
    pub fn parse(text: &str) -> Result<Self, VisionError> {
        let lower = text.trim().to_ascii_lowercase();
        let words: alloc::vec::Vec<&str> = lower.split_whitespace().collect();
        let bad = |why: &str| {
            let names: String = PALETTE
                .iter()
                .map(|c| c.name)
                .collect::<alloc::vec::Vec<_>>()
                .join(", ");
            VisionError::BadLabel(alloc::format!(
                "{text:?}: {why}; write \"[colour] bowl\" or \"[colour] letter X\" with a colour from {names}"
            ))
        };
        let (color, rest) = match words.first() {
            Some(w) if color_index(w).is_some() => (color_index(w), &words[1..]),
            Some(_) => (None, &words[..]),
            None => return Err(bad("empty label")),
        };
        match rest {
            ["bowl"] => Ok(WantedLabel {
                color,
                kind: LabelKind::Bowl,
                letter: None,
            }),
            ["letter"] => Ok(WantedLabel {
                color,
                kind: LabelKind::Letter,
                letter: None,
            }),
            ["letter", l] if l.len() == 1 && l.chars().all(|c| c.is_ascii_alphabetic()) => {
                Ok(WantedLabel {
                    color,
                    kind: LabelKind::Letter,
                    letter: l.chars().next().map(|c| c.to_ascii_uppercase()),
                })
            }
            _ => Err(bad("not a known object")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_three_forms() {
        let b = WantedLabel::parse("Yellow bowl").unwrap();
        assert_eq!(
            (b.kind, b.color, b.letter),
            (LabelKind::Bowl, color_index("yellow"), None)
        );
        let l = WantedLabel::parse("letter o").unwrap();
        assert_eq!(
            (l.kind, l.color, l.letter),
            (LabelKind::Letter, None, Some('O'))
        );
        let cl = WantedLabel::parse(" blue  letter V ").unwrap();
        assert_eq!(cl.color, color_index("blue"));
        assert_eq!(cl.letter, Some('V'));
        assert!(WantedLabel::parse("magenta bowl").is_err());
        assert!(WantedLabel::parse("letter OO").is_err());
        assert!(WantedLabel::parse("").is_err());
    }
}
