flexdyn::model!("models/a.flex", "models/b.flex");

fn main() {}
