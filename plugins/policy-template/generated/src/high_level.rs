use explorllm_policy_sdk::prelude::*;

// Short-horizon task: "Pick the {letter} and place it in the {color} bowl".
pub fn high_level(state: &State) -> Result<Action, String> {
    let letter = state
        .goal_letter()
        .ok_or("the goal letter was not detected")?;
    let bowl = state.goal_bowl().ok_or("the goal bowl was not detected")?;
    if state.is_held(letter) {
        // Holding the right letter: put it in the bowl.
        return Ok(place(bowl));
    }
    if let Some(other) = state.held() {
        // Holding something else: put it down where it came from is unknown,
        // so put it in the nearest bowl that is not the goal bowl.
        let spare = state
            .nearest(other, |o| o.is_bowl() && o.index != bowl.index)
            .ok_or("no spare bowl to drop the wrong letter in")?;
        return Ok(place(spare));
    }
    Ok(pick(letter))
}
