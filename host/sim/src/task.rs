//! The two tasks: instructions, success tests and the reward formulas of the
//! research code (DESIGN.md §3). Pure functions, so each term is tested alone.

use explorllm_api::TaskKind;

/// Short task: a pick farther than this from the goal letter's centre is
/// penalised (research code: 20 px).
pub const SH_PICK_RADIUS_PX: f32 = 20.0;
/// Short task: penalty of a pick far from the goal letter (research code: −0.1).
pub const SH_FAR_PICK_PENALTY: f32 = -0.1;
/// Short task: penalty of a pick that did not attach (research code: −0.1).
pub const SH_FAILED_PICK_PENALTY: f32 = -0.1;
/// Short task: scale of the place penalty −0.2·min(d / 100 px, 1)² (research code).
pub const SH_PLACE_PENALTY: f32 = -0.2;
/// Short task: distance at which the place penalty saturates, pixels (research code: 100).
pub const SH_PLACE_SCALE_PX: f32 = 100.0;
/// Penalty of the wrong primitive: a pick while holding, a place with an
/// empty cup (research code: up to −0.2).
pub const WRONG_PRIMITIVE_PENALTY: f32 = -0.2;
/// Long task: penalty per letter not yet in its bowl, every step (research code: −0.1).
pub const LH_LETTER_OUT_PENALTY: f32 = -0.1;
/// Reward on the step that completes the task (research code: +1).
pub const SUCCESS_REWARD: f32 = 1.0;

/// Default step limit of a short-horizon training episode (paper: 10).
pub const SH_TRAIN_MAX_STEPS: u32 = 10;
/// Default step limit of a short-horizon evaluation episode (paper: 5).
pub const SH_EVAL_MAX_STEPS: u32 = 5;
/// Default step limit of a long-horizon training episode: three pick/place
/// pairs need 6 steps; allowing the same slack per pair as the short task's
/// evaluation limit (5 steps per pair) gives 15 — our choice, the paper
/// does not state it.
pub const LH_TRAIN_MAX_STEPS: u32 = 15;
/// Default step limit of a long-horizon evaluation episode: 6 steps needed,
/// plus one retry per letter (our choice; the paper does not state it).
pub const LH_EVAL_MAX_STEPS: u32 = 9;

/// The instruction text of a short-horizon episode (paper's template
/// "Pick the [pick letter] and place it in the [place color] bowl").
pub fn sh_instruction(letter: &str, bowl_colour: &str) -> String {
    format!("Pick the letter {letter} and place it in the {bowl_colour} bowl")
}

/// The instruction text of the long-horizon task (paper).
pub const LH_INSTRUCTION: &str = "Put all letters in the bowl of the corresponding color";

/// Shaped reward of a short-task pick: `dist_px` from the goal letter's
/// centre, `attached` whether suction took hold, `failed_penalty` the
/// reward of a pick that did not attach (research code:
/// [`SH_FAILED_PICK_PENALTY`]).
pub fn sh_pick_reward(dist_px: f32, attached: bool, failed_penalty: f32) -> f32 {
    let mut r = 0.0;
    if dist_px > SH_PICK_RADIUS_PX {
        r += SH_FAR_PICK_PENALTY;
    }
    if !attached {
        r += failed_penalty;
    }
    r
}

/// Shaped reward of a short-task place at `dist_px` from the goal bowl's
/// centre (without the success bonus).
pub fn sh_place_reward(dist_px: f32) -> f32 {
    let d = (dist_px / SH_PLACE_SCALE_PX).min(1.0);
    SH_PLACE_PENALTY * d * d
}

/// Shaped reward of a long-task step with `letters_out` letters not in
/// their bowls after it (without the success bonus).
pub fn lh_reward(letters_out: usize) -> f32 {
    LH_LETTER_OUT_PENALTY * letters_out as f32
}

/// The default step limit of a task, for training or evaluation.
pub fn default_max_steps(task: TaskKind, evaluation: bool) -> u32 {
    match (task, evaluation) {
        (TaskKind::ShortHorizon, false) => SH_TRAIN_MAX_STEPS,
        (TaskKind::ShortHorizon, true) => SH_EVAL_MAX_STEPS,
        (TaskKind::LongHorizon, false) => LH_TRAIN_MAX_STEPS,
        (TaskKind::LongHorizon, true) => LH_EVAL_MAX_STEPS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reward_terms_follow_the_research_code() {
        let f = SH_FAILED_PICK_PENALTY;
        assert_eq!(sh_pick_reward(5.0, true, f), 0.0);
        assert_eq!(sh_pick_reward(25.0, true, f), -0.1);
        assert_eq!(sh_pick_reward(5.0, false, f), -0.1);
        assert!((sh_pick_reward(25.0, false, f) + 0.2).abs() < 1e-6);
        assert!((sh_pick_reward(25.0, false, -0.5) + 0.6).abs() < 1e-6);
        assert_eq!(sh_pick_reward(5.0, true, -0.5), 0.0);
        assert_eq!(sh_place_reward(0.0), 0.0);
        assert!((sh_place_reward(50.0) + 0.05).abs() < 1e-6);
        assert!((sh_place_reward(400.0) + 0.2).abs() < 1e-6);
        assert!((lh_reward(3) + 0.3).abs() < 1e-6);
        assert_eq!(
            sh_instruction("O", "blue"),
            "Pick the letter O and place it in the blue bowl"
        );
    }
}
