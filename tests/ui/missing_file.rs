flexdyn::model!("models/does_not_exist.flex");

fn main() {}
