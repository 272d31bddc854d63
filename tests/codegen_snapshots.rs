//! Snapshots a person can review: for every example model, the symbolic M(q), K and D one
//! entry per line in canonical form and the numeric matrices at the file's values (or, for a
//! model code generation does not support, the located error); the same for the seed's arm
//! at lumped:1..3; and the generated code of the seed's arm, of Rayleigh–Ritz and of assumed
//! modes.
//!
//! Continuous links (ritz, elements: symbolic M, K, rotor friction, B, Cq, Cv; modes: the
//! symbolic beam parameters) list their numbers from `flexdyn::pipeline::linear_model`,
//! which the generated code equals (tests/codegen.rs), D with modal damping. A matrix larger
//! than [`SHOWN`]×[`SHOWN`] shows its leading block and sums of the rest; a symbolic matrix
//! with more than [`SYMBOLIC_LINES`] non-zero entries shows the first ones and a checksum of
//! the others. The snapshot says so where it happens.

use flexdyn::dsl::continuous;
use flexdyn::dsl::derive::derive;
use flexdyn::dsl::model::{Discretization, Layout, Model, StiffnessRule};
use flexdyn::dsl::sym::{Env, Expr, Var};
use flexdyn::nalgebra::DMatrix;
use std::fmt::Write as _;
use std::path::Path;

/// Rows and columns of a numeric matrix shown in full.
const SHOWN: usize = 6;
/// Non-zero entries of a symbolic matrix shown.
const SYMBOLIC_LINES: usize = 24;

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
    if model.is_continuous_chain() {
        return chain_report(model, source);
    }
    let continuous = model.links.iter().any(|l| {
        !matches!(
            l.method,
            Discretization::Rigid | Discretization::Lumped { .. }
        )
    });
    if continuous {
        return continuous_report(model);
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

fn param_names(model: &Model) -> impl Fn(Var) -> String + '_ {
    |v: Var| match v {
        Var::Param(i) => model.params[i as usize].name.clone(),
        Var::Coord(i) => format!("q{i}"),
        Var::Rate(i) => format!("qd{i}"),
        Var::Time => "t".into(),
    }
}

/// FNV-1a, 64 bits: a checksum of text that does not depend on the platform.
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Non-zero entries one per line (the upper triangle of a symmetric matrix), at most
/// [`SYMBOLIC_LINES`] of them, then a count and a checksum of the rest.
fn symbolic_entries(out: &mut String, name: &str, m: &[Vec<Expr>], model: &Model, symmetric: bool) {
    let names = param_names(model);
    let mut lines = Vec::new();
    for (i, row) in m.iter().enumerate() {
        let skip = if symmetric { i } else { 0 };
        for (j, e) in row.iter().enumerate().skip(skip) {
            if !e.is_zero() {
                lines.push(format!("{name}[{i}][{j}] = {}", e.display(&names)));
            }
        }
    }
    for l in lines.iter().take(SYMBOLIC_LINES) {
        let _ = writeln!(out, "{l}");
    }
    if lines.len() > SYMBOLIC_LINES {
        let rest = &lines[SYMBOLIC_LINES..];
        let _ = writeln!(
            out,
            "… {} more non-zero entries of {name} not shown; FNV-1a 64 of their lines (each \
             with a newline): {:#018x}",
            rest.len(),
            fnv1a(&rest.iter().map(|l| format!("{l}\n")).collect::<String>())
        );
    }
}

/// A numeric matrix: in full up to [`SHOWN`]×[`SHOWN`], else the leading block and the sum
/// and absolute sum of the other entries. Entries below 1e-12 of the largest print as 0
/// (what modal damping leaves of a structural zero is rounding).
fn numeric_matrix(out: &mut String, name: &str, m: &DMatrix<f64>) {
    let scale = m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let chop = |x: f64| if x.abs() <= 1e-12 * scale { 0.0 } else { x };
    let (r, c) = m.shape();
    let (rs, cs) = (r.min(SHOWN), c.min(SHOWN));
    if (rs, cs) == (r, c) {
        let _ = writeln!(out, "{name} =");
    } else {
        let _ = writeln!(out, "{name} ({r}×{c}; the leading {rs}×{cs} block) =");
    }
    for i in 0..rs {
        let cells: Vec<String> = (0..cs)
            .map(|j| format!("{:>16.9e}", chop(m[(i, j)])))
            .collect();
        let _ = writeln!(out, "  {}", cells.join(" "));
    }
    if (rs, cs) != (r, c) {
        let rest: Vec<f64> = (0..r)
            .flat_map(|i| (0..c).map(move |j| (i, j)))
            .filter(|&(i, j)| i >= rs || j >= cs)
            .map(|(i, j)| chop(m[(i, j)]))
            .collect();
        let sum: f64 = rest.iter().sum();
        let abs: f64 = rest.iter().map(|x| x.abs()).sum();
        let _ = writeln!(
            out,
            "  the other {} entries: sum {sum:.9e}, sum of |x| {abs:.9e}",
            rest.len()
        );
    }
}

/// A single continuous link: the symbolic matrices (ritz, elements) or beam parameters
/// (modes), the damping ratios, and the numbers.
fn continuous_report(model: &Model) -> String {
    let nm = flexdyn::pipeline::linear_model(model).expect("the pipeline builds it");
    let link = model
        .links
        .iter()
        .find(|l| {
            !matches!(
                l.method,
                Discretization::Rigid | Discretization::Lumped { .. }
            )
        })
        .expect("a continuous link");
    let mut out = String::new();
    let _ = writeln!(
        out,
        "model {} ({}): {} coordinates",
        model.name,
        link.method.label(),
        nm.coords.len()
    );
    for (i, c) in nm.coords.iter().enumerate() {
        let _ = writeln!(out, "  q{i} = {c}");
    }
    let names = param_names(model);
    if let Discretization::Modes(_) = link.method {
        let bv = continuous::beam_values(model).expect("beam values");
        let _ = writeln!(
            out,
            "\nassumed modes: the numbers come from the runtime at the parameter values; \
             beam_params at the file's values:"
        );
        let _ = writeln!(
            out,
            "  ir = {}, cr = {}, rho = {}, l = {}, ei = {}, mc = {}, jc = {}, gear = {}",
            bv.ir, bv.cr, bv.rho, bv.length, bv.ei, bv.mc, bv.jc, bv.gear
        );
    } else {
        let c = continuous::linear_continuous(model).expect("derives");
        let _ = writeln!(
            out,
            "\nsymbolic (canonical form; M, K, D0 symmetric: upper triangle; zero entries \
             omitted; D0 is D before modal damping)"
        );
        symbolic_entries(&mut out, "M", &c.linear.mass, model, true);
        symbolic_entries(&mut out, "K", &c.linear.stiffness, model, true);
        symbolic_entries(&mut out, "D0", &c.linear.damping, model, true);
        symbolic_entries(&mut out, "B", &c.linear.input, model, false);
        symbolic_entries(&mut out, "Cq", &c.linear.cq, model, false);
        symbolic_entries(&mut out, "Cv", &c.linear.cv, model, false);
        if let Some(q) = &c.quadrature {
            let frozen: Vec<&str> = q
                .frozen
                .iter()
                .map(|&i| model.params[i].name.as_str())
                .collect();
            let _ = writeln!(
                out,
                "quadrature: {} panels of {} points; frozen at the file's values: {}",
                q.panels,
                q.points,
                frozen.join(", ")
            );
        }
    }
    let ratios: Vec<String> = link
        .modal_damping
        .iter()
        .map(|q| {
            flexdyn::dsl::lower::lower(model, &q.expr, &Default::default())
                .map_or_else(|_| q.value.to_string(), |e| e.display(&names).to_string())
        })
        .collect();
    let _ = writeln!(
        out,
        "modal damping ratios (the last repeats over the {} flexible modes): [{}]",
        nm.coords.len() - 1,
        ratios.join(", ")
    );
    let _ = writeln!(
        out,
        "\nnumeric at the file's values (flexdyn::pipeline::linear_model; D with modal damping)"
    );
    numeric_matrix(&mut out, "M", &nm.m);
    numeric_matrix(&mut out, "K", &nm.k);
    numeric_matrix(&mut out, "D", &nm.d);
    numeric_matrix(&mut out, "B", &nm.b);
    numeric_matrix(&mut out, "Cq", &nm.cq);
    if nm.cv.iter().any(|x| *x != 0.0) {
        numeric_matrix(&mut out, "Cv", &nm.cv);
    }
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
    insta::assert_snapshot!(elide_tangent_temporaries(&code));
}

/// The generated code with the `let tN = …;` lines of `nonlinear_tangent` counted instead of
/// shown: some 250 lines of products that tests/codegen.rs checks numerically (against
/// central differences), where the snapshot keeps what a reviewer reads, the signature and
/// which entry accumulates what.
fn elide_tangent_temporaries(code: &str) -> String {
    let mut out = String::new();
    let (mut inside, mut elided) = (false, 0usize);
    for line in code.lines() {
        let t = line.trim_start();
        if t.starts_with("pub fn nonlinear_tangent(") {
            inside = true;
        }
        if inside && t.starts_with("let t") && t.ends_with(';') {
            elided += 1;
            continue;
        }
        if inside && elided > 0 && t.starts_with("let mut kq") {
            let indent = &line[..line.len() - t.len()];
            out.push_str(&format!(
                "{indent}// … {elided} temporaries `let tN = …;` elided\n"
            ));
            inside = false;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

#[test]
fn generated_code_of_ritz_and_modes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in ["seed_ritz", "seed_modes"] {
        let l = load(&root.join(format!("examples/{name}.flex")));
        let code = flexdyn::dsl::codegen::generate_pretty(&l.model, &l.source).expect("generates");
        insta::assert_snapshot!(format!("generated_code_of_{name}"), code);
    }
}

/// A chain with continuous links: the generated module's items (its numbers are the command
/// line's floating-frame assembly at run time, `flexdyn::generated`) and those numbers at
/// rest at the file's values.
fn chain_report(model: &Model, source: &flexdyn::dsl::SourceFile) -> String {
    let code = flexdyn::dsl::codegen::generate_pretty(model, source).expect("generates");
    let mut out = String::new();
    let coords = model.chain_coordinates();
    let _ = writeln!(
        out,
        "model {}: a chain with continuous links, {} coordinates (assembled at run time)",
        model.name,
        coords.len()
    );
    for (i, c) in coords.iter().enumerate() {
        let _ = writeln!(out, "  q{i} = {c}");
    }
    let _ = writeln!(out, "\ngenerated items");
    for line in code.lines() {
        let t = line.trim_start();
        let item = [
            "pub fn ",
            "pub const ",
            "pub struct ",
            "pub type ",
            "fn error_norm",
        ]
        .iter()
        .any(|k| t.starts_with(k));
        if item {
            // The embedded file is the file itself: its length only.
            let shown = match t.find(" = \"") {
                Some(at) if t.starts_with("pub const SOURCE:") => {
                    format!("{} = <the file, {} bytes>", &t[..at], source.text.len())
                }
                _ => t.trim_end_matches(['{', ' ']).to_string(),
            };
            let _ = writeln!(out, "  {shown}");
        }
    }
    let nm = flexdyn::chain::linear_model(model, None).expect("the chain assembles");
    let _ = writeln!(out, "\nnumeric at the file's values (at rest)");
    numeric_matrix(&mut out, "M", &nm.m);
    numeric_matrix(&mut out, "K", &nm.k);
    numeric_matrix(&mut out, "D", &nm.d);
    out
}
