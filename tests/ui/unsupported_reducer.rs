flexdyn::model!("models/ritz_elastic_reducer.flex");

fn main() {}
