flexdyn::model!("models/ritz_two_links.flex");

fn main() {}
