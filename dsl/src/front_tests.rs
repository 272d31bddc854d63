//! Front end under hostile input: deep and long files, a byte-order mark, control
//! characters, files with many mistakes. Each test would fail on the defect it names
//! (a stack overflow, a quadratic rendering, a raw escape byte, a missing caret, an error
//! hidden behind another).

use crate::{LoadError, load_str};

fn errors(name: &str, src: &str) -> LoadError {
    match load_str(name, src) {
        Ok(_) => panic!("{name} checked clean"),
        Err(e) => e,
    }
}

/// Run `f` on a thread with a small stack, as a proc-macro or a test thread might have, so
/// that recursion per parameter or per nesting level would overflow it.
fn on_small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(1 << 20)
        .spawn(f)
        .expect("thread")
        .join()
        .expect("no stack overflow")
}

const ARM: &str = "\nlink blade { length = 1 [m]; mass = 1 [kg]; EI = 1 [N*m^2]; discretize = lumped(joints = 2) }\n\
actuator motor { inertia = 1 [kg*m^2] }\nchain = ground, motor, blade\n";

#[test]
fn a_chain_of_60000_parameters_resolves_without_recursion() {
    let mut src = String::from("model m\n");
    let n = 60_000;
    for i in 1..n {
        src.push_str(&format!("param c{i} = c{}\n", i + 1));
    }
    src.push_str(&format!("param c{n} = 2 [m]\n"));
    src.push_str(ARM);
    src = src.replace("length = 1 [m]", "length = c1");
    let model = on_small_stack(move || load_str("chain.flex", &src).map(|l| l.model));
    let model = model.unwrap_or_else(|e| panic!("{}", e.render()));
    assert_eq!(model.params.len(), n);
    assert_eq!(model.params[0].value, 2.0);
    // Every parameter after those it reads: c60000 first, c1 last.
    assert_eq!(model.param_order.first(), Some(&(n - 1)));
    assert_eq!(model.param_order.last(), Some(&0));

    // The same chain closed into a cycle is one error that names it.
    let mut src = String::from("model m\n");
    for i in 1..n {
        src.push_str(&format!("param c{i} = c{}\n", i + 1));
    }
    src.push_str(&format!("param c{n} = c1\n"));
    let e = on_small_stack(move || errors("cycle.flex", &src).render());
    assert!(
        e.contains("depend on each other in a cycle: c1 → c2 → "),
        "{e}"
    );
    assert!(e.contains("1 error found"), "{}", &e[e.len() - 200..]);
}

#[test]
fn nesting_past_the_bounds_is_a_located_error_that_states_the_limit() {
    let cases = [
        (
            format!("{}1{}", "(".repeat(100_000), ")".repeat(100_000)),
            "brackets nested more than 32 deep",
        ),
        (
            vec!["b"; 100_000].join("+"),
            "more than 256 operators in a row",
        ),
        (
            vec!["b"; 100_000].join("^"),
            "more than 256 `^` in one statement",
        ),
        (
            format!("{}0", "if b > 0 then 1 else ".repeat(100_000)),
            "more than 256 `if` in one statement",
        ),
        (
            format!("{}0", "if b > 0 then 1 else ".repeat(300)),
            "more than 256 `if` in one statement",
        ),
        (
            format!("{}b", "-".repeat(100_000)),
            "more than 256 prefix operators",
        ),
    ];
    for (expr, want) in cases {
        let src = format!("model m\nparam b = 1\nparam a = {expr}\n");
        let text = on_small_stack(move || errors("deep.flex", &src).render());
        assert!(
            text.contains(want),
            "{want}: {}",
            &text[..text.len().min(600)]
        );
        assert!(
            text.contains("--> deep.flex:3:"),
            "{}",
            &text[..600.min(text.len())]
        );
        // The quoted line is cut to a window, not echoed 100,000 characters long.
        assert!(text.len() < 2_000, "{} bytes", text.len());
    }
    // 200 nested `if`s are within the bounds.
    let src = format!(
        "model m\nparam b = 1\nparam a = {}0\n{ARM}",
        "if b > 0 then 1 else ".repeat(200)
    );
    on_small_stack(move || load_str("ok.flex", &src).map(|_| ()))
        .unwrap_or_else(|e| panic!("{}", e.render()));
}

#[test]
fn a_byte_order_mark_is_skipped_and_columns_stay_right() {
    let src = format!("\u{feff}# a comment first\nmodel m\n{ARM}");
    load_str("bom.flex", &src).unwrap_or_else(|e| panic!("{}", e.render()));
    let e = errors("bom.flex", "\u{feff}model m\nparam a = 1 [kgg]\n");
    let text = e.render();
    assert!(text.contains("--> bom.flex:2:14"), "{text}");
    assert!(!text.contains('\u{feff}'), "{text}");
    let bytes = [b"\xef\xbb\xbf".as_slice(), b"model m\n\xff\n"].concat();
    let e = crate::load_bytes("bom.flex", &bytes)
        .err()
        .map(|e| e.render());
    assert!(e.is_some_and(|t| t.contains("bom.flex:2:1")));
}

#[test]
fn garbage_renders_at_most_fifty_diagnostics_and_counts_the_rest() {
    let src = format!("model m\n{}", "@@ garbage line\n".repeat(20_000));
    let e = errors("garbage.flex", &src);
    assert_eq!(e.diagnostics.len(), 20_000);
    let text = e.render();
    assert_eq!(
        text.matches("\nerror").count() + 1,
        51,
        "50 shown and the count"
    );
    assert!(
        text.contains("… and 19950 more errors (only the first 50 are shown)"),
        "{text}"
    );
    assert!(
        text.ends_with("garbage.flex: 20000 errors found\n"),
        "{}",
        &text[text.len() - 200..]
    );
    // The last shown is line 51, found by the line table.
    assert!(text.contains("--> garbage.flex:51:1"), "{text}");
}

#[test]
fn control_characters_are_shown_escaped_with_aligned_carets() {
    // An OSC title sequence, BEL and an erase-screen sequence in a value.
    let e = errors(
        "esc.flex",
        "model m\nparam mc = 6.1 \u{1b}]0;title\u{7}\u{1b}[2J [kg]\n",
    );
    let text = e.render();
    assert!(
        !text.chars().any(|c| c.is_control() && c != '\n'),
        "{text:?}"
    );
    assert!(text.contains("\\u{1b}]0;title\\u{7}\\u{1b}[2J"), "{text}");
    assert!(text.contains("--> esc.flex:2:16"), "{text}");
    // The caret is under the escaped ESC: column 16 of the line, after the `2 | ` gutter.
    let lines: Vec<&str> = text.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.starts_with("2 | "))
        .expect("quoted line");
    let caret = lines[at + 1].find('^').expect("caret");
    assert_eq!(&lines[at][caret..caret + 6], "\\u{1b}", "{text}");

    // Zero-width offenders get a visible caret: NUL, form feed, a combining accent, DEL.
    for bad in ['\u{0}', '\u{c}', '\u{301}', '\u{7f}', '\u{9b}', '\u{200b}'] {
        let src = format!("model m\nparam a = 1 {bad}\n");
        let text = errors("z.flex", &src).render();
        assert!(!text.contains(bad), "{bad:?}: {text}");
        let esc = format!("\\u{{{:x}}}", bad as u32);
        let lines: Vec<&str> = text.lines().collect();
        let at = lines
            .iter()
            .position(|l| l.starts_with("2 | "))
            .expect("quoted line");
        let caret = lines[at + 1]
            .find('^')
            .unwrap_or_else(|| panic!("{bad:?}: {text}"));
        assert_eq!(&lines[at][caret..caret + esc.len()], esc, "{bad:?}: {text}");
    }
}

#[test]
fn nine_mistakes_in_several_blocks_are_reported_in_one_run() {
    let src = include_str!("../../tests/bad/nine_mistakes.flex");
    let e = errors("nine_mistakes.flex", src);
    let messages: Vec<String> = e.diagnostics.errors().map(|d| d.message.clone()).collect();
    assert_eq!(messages.len(), 9, "{}", e.render());
    // Each numbered comment of the fixture marks the line of one error.
    let mut lines: Vec<usize> = e
        .diagnostics
        .errors()
        .map(|d| e.source.line_col(d.span.start).0)
        .collect();
    lines.sort_unstable();
    let marked: Vec<usize> = src
        .lines()
        .enumerate()
        .filter(|(_, l)| {
            l.contains("# ")
                && l.split("# ")
                    .nth(1)
                    .is_some_and(|c| c.starts_with(char::is_numeric))
        })
        .map(|(i, _)| i + 1)
        .collect();
    assert_eq!(lines, marked, "{}", e.render());
}

#[test]
fn a_dimension_error_points_at_the_definition_and_the_use() {
    let src = format!(
        "model m\nparam EI = 77 [kg]\n{}",
        ARM.replace("EI = 1 [N*m^2]", "EI = EI")
    );
    let e = errors("dim.flex", &src);
    let d = e.diagnostics.errors().next().expect("one error");
    assert_eq!(e.source.line_col(d.span.start), (2, 12), "{}", e.render());
    assert_eq!(d.related.len(), 1);
    assert_eq!(e.source.line_col(d.related[0].0.start).0, 3);
}

#[test]
fn messages_say_what_was_expected() {
    // An unknown experiment field: the fields and the inputs, each once.
    let src = format!(
        "model m{ARM}input u = motor.torque\noutput y = motor.angle\n\
         experiment e {{\n duration = 1 [s]\n sample = 0.1 [s]\n u = 1\n q = 3\n}}\n"
    );
    let text = errors("q.flex", &src).render();
    assert!(
        text.contains("expected an experiment field: `duration`, `sample`, `initial PATH = …` or an input name: `u`"),
        "{text}"
    );

    // A missing `}`: reported at the block that is not closed, and the next block is read.
    let src = "model m\nlink blade {\n length = 1 [m]\nactuator motor { inertia = 1 [kg] }\n";
    let e = errors("brace.flex", src);
    let text = e.render();
    assert!(
        text.contains("`link blade {` is not closed: expected `}` before the next statement"),
        "{text}"
    );
    assert!(text.contains("--> brace.flex:2:12"), "{text}");
    assert!(!text.contains("expected a name"), "{text}");
    // The actuator after it was parsed and checked: its wrong inertia is reported too.
    assert!(
        text.contains("`inertia` must have dimension kg*m^2"),
        "{text}"
    );

    // A missing `else`.
    let src = "model m\nparam a = if 1 > 0 then 2\n";
    let text = errors("else.flex", src).render();
    assert!(text.contains("syntax error: expected `else`"), "{text}");

    // `[rpm]` is an angular speed.
    let src = format!("model m\nparam w = 3000 [rpm]\n{ARM}");
    let l = load_str("rpm.flex", &src).unwrap_or_else(|e| panic!("{}", e.render()));
    assert!((l.model.params[0].value - 100.0 * std::f64::consts::PI).abs() < 1e-12);
}
