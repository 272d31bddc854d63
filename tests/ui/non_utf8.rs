flexdyn::model!("models/non_utf8.flex");

fn main() {}
