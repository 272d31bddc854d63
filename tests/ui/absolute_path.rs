flexdyn::model!("/home/me/arm.flex");

fn main() {}
