//! Conversions between the host bindings' WIT types and the `explorllm-api`
//! types. The two mirror each other field by field, so one macro per record
//! writes both directions; [`Conv`] does the element-wise work for lists
//! and options (a list of plain numbers is moved, not copied).

use crate::bindings::wit;
use explorllm_api as api;

/// Converts a value into its mirror type.
pub trait Conv<T> {
    /// The converted value.
    fn conv(self) -> T;
}

macro_rules! identity {
    ($($t:ty),*) => { $(impl Conv<$t> for $t { #[inline] fn conv(self) -> $t { self } })* };
}
identity!(bool, u8, u32, u64, f32, f64, String);

impl<A: Conv<B>, B> Conv<Vec<B>> for Vec<A> {
    #[inline]
    fn conv(self) -> Vec<B> {
        self.into_iter().map(Conv::conv).collect()
    }
}

impl<A: Conv<B>, B> Conv<Option<B>> for Option<A> {
    #[inline]
    fn conv(self) -> Option<B> {
        self.map(Conv::conv)
    }
}

impl Conv<[f32; 3]> for (f32, f32, f32) {
    fn conv(self) -> [f32; 3] {
        [self.0, self.1, self.2]
    }
}

impl Conv<(f32, f32, f32)> for [f32; 3] {
    fn conv(self) -> (f32, f32, f32) {
        (self[0], self[1], self[2])
    }
}

/// Both directions for an enum whose cases have the same names.
macro_rules! enumeration {
    ($a:path, $b:path { $($c:ident),* $(,)? }) => {
        impl Conv<$b> for $a {
            #[inline]
            fn conv(self) -> $b { match self { $(<$a>::$c => <$b>::$c),* } }
        }
        impl Conv<$a> for $b {
            #[inline]
            fn conv(self) -> $a { match self { $(<$b>::$c => <$a>::$c),* } }
        }
    };
}

/// Both directions for a record whose fields have the same names
/// (`WitName = ApiName` where the two spell the type differently).
macro_rules! mirror {
    ($a:ident { $($f:ident),* $(,)? }) => { mirror!($a = $a { $($f),* }); };
    ($w:ident = $a:ident { $($f:ident),* $(,)? }) => {
        impl Conv<api::$a> for wit::$w {
            #[inline]
            fn conv(self) -> api::$a { api::$a { $($f: self.$f.conv()),* } }
        }
        impl Conv<wit::$w> for api::$a {
            #[inline]
            fn conv(self) -> wit::$w { wit::$w { $($f: self.$f.conv()),* } }
        }
    };
}

enumeration!(wit::Primitive, api::Primitive { Pick, Place });
enumeration!(wit::ObjectKind, api::ObjectKind { Letter, Bowl });
enumeration!(
    wit::TaskKind,
    api::TaskKind {
        ShortHorizon,
        LongHorizon
    }
);
enumeration!(
    wit::InitMode,
    api::InitMode {
        NoOverlap,
        AllowOverlap
    }
);
enumeration!(wit::Split, api::Split { Seen, Unseen });
enumeration!(
    wit::StepError,
    api::StepError {
        None,
        LowLevel,
        HighLevel
    }
);

mirror!(PluginInfo {
    name,
    version,
    description
});
mirror!(Point { x, y });
mirror!(Bbox = BBox { min, max });
mirror!(RgbdImage {
    width,
    height,
    rgb,
    depth
});
mirror!(Metric { name, value });
mirror!(TaskConfig {
    task,
    init,
    colors,
    letters,
    max_steps
});
mirror!(Goal { pick, place });
mirror!(ObjectTruth {
    label,
    kind,
    name,
    color,
    centre,
    bbox,
    position,
    in_hand
});
mirror!(SimObservation {
    image,
    mask,
    objects,
    holding,
    instruction,
    goal,
    step
});
mirror!(SimAction {
    primitive,
    position
});
mirror!(StepInfo {
    shaped_reward,
    sparse_reward,
    success,
    error,
    clipped,
    attached,
    metrics
});
mirror!(StepResult {
    observation,
    reward,
    terminated,
    truncated,
    info
});
mirror!(Detection {
    label,
    bbox,
    centre,
    score
});
mirror!(PolicyObject {
    label,
    kind,
    name,
    color,
    centre,
    bbox,
    present
});
mirror!(LastAction {
    primitive,
    object,
    succeeded
});
mirror!(PolicyState {
    task,
    instruction,
    goal,
    objects,
    holding,
    last_action,
    step
});
mirror!(HighLevelAction { primitive, object });
mirror!(AffordanceMap {
    width,
    height,
    values
});
mirror!(AgentObservation {
    num_objects,
    crop_size,
    crops,
    centres,
    in_hand,
    goal,
    index,
    present,
    missed
});
mirror!(Transition {
    observation,
    action,
    reward,
    next_observation,
    terminated,
    truncated
});
