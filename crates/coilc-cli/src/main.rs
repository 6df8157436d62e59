//! The `coilc` command-line tool.

fn main() {
    println!("coilc");
}
