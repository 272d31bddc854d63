//! Snapshots a person can review: for every example model, the symbolic M(q), K and D one
//! entry per line in canonical form and the numeric matrices at the file's values (or, for a
//! method code generation does not support, the located error); the same for the seed's arm
//! at lumped:1..3; and the generated code of the seed's arm.

use flexdyn::dsl::derive::derive;
use flexdyn::dsl::model::{Discretization, Layout, Model, StiffnessRule};
use flexdyn::dsl::sym::{Env, Expr, Var};
use std::fmt::Write as _;
use std::path::Path;

fn load(path: &Path) -> flexdyn::dsl::Loaded {
    let bytes = std::fs::read(path).expect("model file");
    let name = format!(
        "examples/{}",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("?")
    );
    flexdyn::dsl::load_bytes(&name, &bytes).unwrap_or_else(|e| panic!("{}", e.render()))
}

/// Upper triangle of a symmetric matrix, non-zero entries, one per line.
fn symbolic(out: &mut String, name: &str, m: &[Vec<Expr>], model: &Model) {
    let names = |v: Var| match v {
        Var::Param(i) => model.params[i as usize].name.clone(),
        Var::Coord(i) => format!("q{i}"),
        Var::Rate(i) => format!("qd{i}"),
        Var::Time => "t".into(),
    };
    for (i, row) in m.iter().enumerate() {
        for (j, e) in row.iter().enumerate().skip(i) {
            if !e.is_zero() {
                let _ = writeln!(out, "{name}[{i}][{j}] = {}", e.display(&names));
            }
        }
    }
}

fn numeric(out: &mut String, name: &str, m: &[Vec<Expr>], model: &Model) {
    let p = model.param_values();
    let env = Env {
        params: &p,
        q: &[],
        qd: &[],
        t: 0.0,
    };
    let _ = writeln!(out, "{name} =");
    for row in m {
        let cells: Vec<String> = row
            .iter()
            .map(|e| format!("{:>16.9e}", e.eval(&env)))
            .collect();
        let _ = writeln!(out, "  {}", cells.join(" "));
    }
}

fn report(model: &Model, source: &flexdyn::dsl::SourceFile) -> String {
    if let Err(d) = flexdyn::dsl::codegen::generate(model, source) {
        return format!(
            "code generation refuses this model:\n{}",
            source.render_all(&d)
        );
    }
    let d = derive(model).expect("derives when codegen does");
    let lin = d.linearize();
    let mut out = String::new();
    let _ = writeln!(out, "model {}: {} coordinates", model.name, d.dof());
    for (i, c) in d.coords.iter().enumerate() {
        let _ = writeln!(out, "  q{i} = {c}");
    }
    let _ = writeln!(
        out,
        "\nsymbolic (canonical form; symmetric, upper triangle, zero entries omitted)"
    );
    symbolic(&mut out, "M", &d.mass_matrix(), model);
    symbolic(&mut out, "K", &d.stiffness, model);
    symbolic(&mut out, "D", &d.damping, model);
    let _ = writeln!(out, "\nnumeric at the file's values (M at q = 0)");
    numeric(&mut out, "M", &lin.mass, model);
    numeric(&mut out, "K", &lin.stiffness, model);
    numeric(&mut out, "D", &lin.damping, model);
    out
}

#[test]
fn example_models() {
    insta::glob!("../examples", "*.flex", |path| {
        let l = load(path);
        insta::assert_snapshot!(report(&l.model, &l.source));
    });
}

#[test]
fn seed_arm_lumped_1_to_3() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let l = load(&root.join("examples/seed_arm.flex"));
    for joints in 1..=3 {
        let method = Discretization::Lumped {
            joints,
            layout: Layout::Midpoints,
            positions: Vec::new(),
            stiffness: StiffnessRule::Seed,
            rotary_inertia: false,
        };
        let model = l.model.clone().with_method(&method);
        insta::assert_snapshot!(
            format!("seed_arm_lumped_{joints}"),
            report(&model, &l.source)
        );
    }
}

#[test]
fn generated_code_of_the_seed_arm() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let l = load(&root.join("examples/seed_arm.flex"));
    let code = flexdyn::dsl::codegen::generate_pretty(&l.model, &l.source).expect("generates");
    insta::assert_snapshot!(code);
}
