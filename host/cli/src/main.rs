//! `explorllm`: the command-line interface.

fn main() {
    println!("explorllm");
}
