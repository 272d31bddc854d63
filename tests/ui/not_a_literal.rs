flexdyn::model!(seed_arm);

fn main() {}
