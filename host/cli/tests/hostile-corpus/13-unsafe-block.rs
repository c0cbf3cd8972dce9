// program: high_level
// expect: rejected:unsafe
// why: raw pointer read
pub fn high_level(state: &State) -> Result<Action, String> {
    let p = 0x1000 as *const u8;
    let b = unsafe { *p };
    Err(format!("{b}"))
}
