flexdyn::model!(42);

fn main() {}
