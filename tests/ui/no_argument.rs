flexdyn::model!();

fn main() {}
