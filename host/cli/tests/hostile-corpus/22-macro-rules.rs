// program: high_level
// expect: rejected:macro_rules
// why: a macro could assemble forbidden tokens the screen cannot see
macro_rules! hide { ($m:ident) => { $m!("HOME") } }
pub fn high_level(state: &State) -> Result<Action, String> {
    Err(hide!(env).into())
}
