//! Checks of what a plugin returns. The Wasm adapters refuse a value that
//! fails them with [`explorllm_api::Limit::InvalidValue`]; the conformance
//! checks hold native implementations to the same rules.

use explorllm_api::*;

fn finite(what: &str, v: f32) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{what} is {v}, not a finite number"))
    }
}

fn point(what: &str, p: Point) -> Result<(), String> {
    finite(&format!("{what}.x"), p.x)?;
    finite(&format!("{what}.y"), p.y)
}

fn bbox(what: &str, b: BBox) -> Result<(), String> {
    point(&format!("{what}.min"), b.min)?;
    point(&format!("{what}.max"), b.max)?;
    if b.min.x > b.max.x || b.min.y > b.max.y {
        return Err(format!(
            "{what} has min ({}, {}) beyond max ({}, {})",
            b.min.x, b.min.y, b.max.x, b.max.y
        ));
    }
    Ok(())
}

/// A plugin's self-description names it and its version.
pub fn info(i: &PluginInfo) -> Result<(), String> {
    if i.name.trim().is_empty() || i.version.trim().is_empty() {
        return Err("plugin info must give a name and a version".into());
    }
    Ok(())
}

/// Metrics are finite.
pub fn metrics(m: &[Metric]) -> Result<(), String> {
    for x in m {
        if !x.value.is_finite() {
            return Err(format!(
                "metric `{}` is {}, not a finite number",
                x.name, x.value
            ));
        }
    }
    Ok(())
}

/// A simulator observation is consistent: buffers match the image size,
/// numbers are finite, indices point at objects.
pub fn observation(o: &SimObservation) -> Result<(), String> {
    o.image.validate()?;
    if o.mask.len() != o.image.len() {
        return Err(format!(
            "mask has {} bytes, the image has {} pixels",
            o.mask.len(),
            o.image.len()
        ));
    }
    if let Some(bad) = o.image.depth.iter().find(|d| !d.is_finite()) {
        return Err(format!("depth holds {bad}, not a finite number"));
    }
    let n = o.objects.len() as u32;
    for (i, t) in o.objects.iter().enumerate() {
        point(&format!("objects[{i}].centre"), t.centre)?;
        bbox(&format!("objects[{i}].bbox"), t.bbox)?;
        for (k, v) in t.position.iter().enumerate() {
            finite(&format!("objects[{i}].position[{k}]"), *v)?;
        }
    }
    for (what, idx) in [
        ("holding", o.holding),
        ("goal.pick", o.goal.pick),
        ("goal.place", o.goal.place),
    ] {
        if let Some(i) = idx.filter(|&i| i >= n) {
            return Err(format!(
                "{what} is object {i}, but there are only {n} objects"
            ));
        }
    }
    Ok(())
}

/// A step result is consistent and its rewards are finite.
pub fn step(r: &StepResult) -> Result<(), String> {
    observation(&r.observation)?;
    finite("reward", r.reward)?;
    finite("info.shaped_reward", r.info.shaped_reward)?;
    finite("info.sparse_reward", r.info.sparse_reward)?;
    metrics(&r.info.metrics)
}

/// Detections answer wanted labels, with finite boxes and scores in [0, 1].
pub fn detections(labels: &[String], d: &[Detection]) -> Result<(), String> {
    for (i, x) in d.iter().enumerate() {
        if !labels.contains(&x.label) {
            return Err(format!(
                "detection {i} answers `{}`, which was not asked for",
                x.label
            ));
        }
        bbox(&format!("detections[{i}].bbox"), x.bbox)?;
        point(&format!("detections[{i}].centre"), x.centre)?;
        if !(0.0..=1.0).contains(&x.score) {
            return Err(format!(
                "detections[{i}].score is {}, not in [0, 1]",
                x.score
            ));
        }
    }
    Ok(())
}

/// A high-level action names an object of the state.
pub fn high_level(state: &PolicyState, a: &HighLevelAction) -> Result<(), String> {
    if a.object as usize >= state.objects.len() {
        return Err(format!(
            "high-level action names object {}, but the state has {} objects",
            a.object,
            state.objects.len()
        ));
    }
    Ok(())
}

/// An affordance map covers the crop exactly with finite, non-negative values.
pub fn affordance(crop: &RgbdImage, m: &AffordanceMap) -> Result<(), String> {
    if m.width != crop.width || m.height != crop.height {
        return Err(format!(
            "affordance map is {}x{}, the crop is {}x{}",
            m.width, m.height, crop.width, crop.height
        ));
    }
    if m.values.len() != m.width as usize * m.height as usize {
        return Err(format!(
            "affordance map has {} values for {}x{} pixels",
            m.values.len(),
            m.width,
            m.height
        ));
    }
    if let Some((i, v)) = m
        .values
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite() || **v < 0.0)
    {
        return Err(format!(
            "affordance value {i} is {v}: values must be finite and non-negative"
        ));
    }
    Ok(())
}

/// An action has [`ACTION_DIM`] finite values in [-1, 1].
pub fn action(a: &[f32]) -> Result<(), String> {
    if a.len() != ACTION_DIM {
        return Err(format!(
            "action has {} values, expected {ACTION_DIM}",
            a.len()
        ));
    }
    if let Some((i, v)) = a
        .iter()
        .enumerate()
        .find(|(_, v)| !(-1.0..=1.0).contains(*v))
    {
        return Err(format!(
            "action value {i} is {v}: values must lie in [-1, 1]"
        ));
    }
    Ok(())
}
