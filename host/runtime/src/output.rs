//! Counting the bytes a guest call returned, for the output cap.

use explorllm_api::*;

/// The number of bytes a returned value occupies as the canonical ABI lays
/// it out: strings by their length, lists by element size times length,
/// fixed fields by their size.
pub(crate) trait OutputBytes {
    /// Bytes of this value.
    fn output_bytes(&self) -> usize;
}

macro_rules! fixed {
    ($($t:ty),*) => { $(impl OutputBytes for $t { fn output_bytes(&self) -> usize { std::mem::size_of::<$t>() } })* };
}
fixed!(
    (),
    bool,
    u8,
    u32,
    u64,
    f32,
    f64,
    Point,
    BBox,
    HighLevelAction,
    Goal,
    Primitive,
    StepError
);

impl OutputBytes for String {
    fn output_bytes(&self) -> usize {
        self.len()
    }
}

impl<T: OutputBytes> OutputBytes for Vec<T> {
    fn output_bytes(&self) -> usize {
        self.iter().map(OutputBytes::output_bytes).sum()
    }
}

impl OutputBytes for PluginInfo {
    fn output_bytes(&self) -> usize {
        self.name.len() + self.version.len() + self.description.len()
    }
}

impl OutputBytes for RgbdImage {
    fn output_bytes(&self) -> usize {
        8 + self.rgb.len() + self.depth.len() * 4
    }
}

impl OutputBytes for Metric {
    fn output_bytes(&self) -> usize {
        self.name.len() + 8
    }
}

impl OutputBytes for ObjectTruth {
    fn output_bytes(&self) -> usize {
        self.label.len() + self.name.len() + self.color.len() + 8 + 16 + 12 + 2
    }
}

impl OutputBytes for SimObservation {
    fn output_bytes(&self) -> usize {
        self.image.output_bytes()
            + self.mask.len()
            + self.objects.output_bytes()
            + self.instruction.len()
            + 32
    }
}

impl OutputBytes for StepResult {
    fn output_bytes(&self) -> usize {
        self.observation.output_bytes() + self.info.metrics.output_bytes() + 24
    }
}

impl OutputBytes for Detection {
    fn output_bytes(&self) -> usize {
        self.label.len() + 28
    }
}

impl OutputBytes for AffordanceMap {
    fn output_bytes(&self) -> usize {
        8 + self.values.len() * 4
    }
}
