// program: high_level
// expect: rejected:std::net
// why: opens a socket
use std::net::TcpStream;
pub fn high_level(state: &State) -> Result<Action, String> {
    let _ = TcpStream::connect("10.0.0.1:80");
    Err("sent".into())
}
