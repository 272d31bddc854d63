flexdyn::model!("models/modes.flex");

fn main() {}
