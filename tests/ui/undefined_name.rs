flexdyn::model!("models/undefined_name.flex");

fn main() {}
