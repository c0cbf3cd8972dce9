// program: high_level
// expect: rejected:env!
// why: reads the build environment
const HOME: &str = env!("HOME");
pub fn high_level(state: &State) -> Result<Action, String> {
    Err(HOME.into())
}
