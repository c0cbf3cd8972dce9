//! What can be on the table: the letters (Ravens kitting meshes), the bowl,
//! and the colour sets, with the seen/unseen splits of the paper.

use explorllm_api::Split;

/// One letter shape: its name and the shipped decomposition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LetterShape {
    /// The letter, e.g. `"O"`.
    pub name: &'static str,
    /// The Ravens kitting mesh number (`assets/ravens/kitting/NN.obj`).
    pub code: &'static str,
    /// The precomputed convex parts (`assets/hulls/NN.hulls`).
    pub hulls: &'static str,
}

macro_rules! letter {
    ($name:literal, $code:literal) => {
        LetterShape {
            name: $name,
            code: $code,
            hulls: include_str!(concat!("../assets/hulls/", $code, ".hulls")),
        }
    };
}

/// Every letter the simulator knows (DESIGN.md §3: R=00, A=01, T=05, G=12,
/// V=13, E=14, L=15, O=16).
pub const LETTERS: [LetterShape; 8] = [
    letter!("R", "00"),
    letter!("A", "01"),
    letter!("T", "05"),
    letter!("G", "12"),
    letter!("V", "13"),
    letter!("E", "14"),
    letter!("L", "15"),
    letter!("O", "16"),
];

/// The letters seen in training (paper: O, R, V).
pub const SEEN_LETTERS: [&str; 3] = ["O", "R", "V"];
/// Letters held out for the generalisation test (paper: T, G; A, E, L are
/// further unseen Ravens letters).
pub const UNSEEN_LETTERS: [&str; 5] = ["T", "G", "A", "E", "L"];

/// The bowl's convex parts (Ravens `bowl/cup.obj`, already a decomposition).
pub const BOWL_HULLS: &str = include_str!("../assets/hulls/bowl.hulls");

/// A named colour, 8-bit sRGB.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Colour {
    /// Name used in labels and instructions.
    pub name: &'static str,
    /// Red, green, blue.
    pub rgb: [u8; 3],
}

/// Ravens' palette (the Tableau colours of `ravens/utils/utils.py`), the
/// ones the paper's splits use.
pub const COLOURS: [Colour; 6] = [
    Colour {
        name: "yellow",
        rgb: [237, 201, 72],
    },
    Colour {
        name: "green",
        rgb: [89, 169, 79],
    },
    Colour {
        name: "blue",
        rgb: [78, 121, 167],
    },
    Colour {
        name: "cyan",
        rgb: [118, 183, 178],
    },
    Colour {
        name: "orange",
        rgb: [242, 142, 43],
    },
    Colour {
        name: "pink",
        rgb: [255, 157, 167],
    },
];

/// Colours seen in training (paper: yellow, green, blue).
pub const SEEN_COLOURS: [&str; 3] = ["yellow", "green", "blue"];
/// Colours held out (paper: cyan, orange, pink).
pub const UNSEEN_COLOURS: [&str; 3] = ["cyan", "orange", "pink"];

/// The table's colour: a neutral mid grey that none of the object colours is close to.
pub const TABLE_RGB: [u8; 3] = [105, 105, 110];

/// The letter names of a split.
pub fn letters_of(split: Split) -> &'static [&'static str] {
    match split {
        Split::Seen => &SEEN_LETTERS,
        Split::Unseen => &UNSEEN_LETTERS,
    }
}

/// The colour names of a split.
pub fn colours_of(split: Split) -> &'static [&'static str] {
    match split {
        Split::Seen => &SEEN_COLOURS,
        Split::Unseen => &UNSEEN_COLOURS,
    }
}

/// Looks a colour up by name.
pub fn colour(name: &str) -> Option<Colour> {
    COLOURS.iter().copied().find(|c| c.name == name)
}

/// Looks a letter up by name.
pub fn letter(name: &str) -> Option<LetterShape> {
    LETTERS.iter().copied().find(|l| l.name == name)
}
