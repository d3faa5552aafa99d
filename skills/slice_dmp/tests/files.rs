//! Reading and writing: bad CSVs and DMP files are refused with the file and line at fault.

use sous_slice_dmp::{
    Error, FitOptions, SliceDmp, TeachingStyle, Trajectory, fit_slice_dmp, generate_demos,
};

fn good_rows(n: usize) -> String {
    (0..n)
        .map(|k| {
            format!(
                "{},{},0.0,{}\n",
                k as f64 * 0.01,
                0.001 * k as f64,
                -0.0005 * k as f64
            )
        })
        .collect()
}

fn csv_error(text: &str) -> (usize, String) {
    match Trajectory::from_csv_str(text, "demo.csv") {
        Err(e @ Error::Csv { line, .. }) => {
            let shown = e.to_string();
            assert!(shown.starts_with(&format!("demo.csv:{line}: ")), "{shown}");
            (line, shown)
        }
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

#[test]
fn a_good_csv_reads_and_round_trips() {
    let text = format!("t,x,y,z\n{}", good_rows(12));
    let t = Trajectory::from_csv_str(&text, "demo.csv").expect("reads");
    assert_eq!(t.len(), 12);
    assert_eq!(t.x[3], 0.003);
    // Written back to a microsecond and 0.1 µm.
    let again = Trajectory::from_csv_str(&t.to_csv_string(), "again.csv").expect("reads back");
    for (a, b) in [
        (&again.t, &t.t),
        (&again.x, &t.x),
        (&again.y, &t.y),
        (&again.z, &t.z),
    ] {
        assert!(a.iter().zip(b).all(|(p, q)| (p - q).abs() < 1e-7));
    }
    // Spaces around fields, CRLF line ends and blank lines are accepted.
    let loose = format!(
        " t , x , y , z \r\n\r\n{}",
        good_rows(12).replace('\n', "\r\n")
    );
    assert_eq!(
        Trajectory::from_csv_str(&loose, "demo.csv").expect("reads"),
        t
    );
}

#[test]
fn bad_csvs_are_refused_at_the_line_at_fault() {
    let rows = good_rows(12);
    let cases: Vec<(String, usize, &str)> = vec![
        (String::new(), 1, "empty file"),
        (rows.clone(), 1, "missing header"),
        (format!("t,x,z\n{rows}"), 1, "wrong columns"),
        (format!("time,x,y,z\n{rows}"), 1, "wrong columns"),
        (
            format!("t,x,y,z\n{}0.5,0.1,0.2\n", good_rows(3)),
            5,
            "expected 4 columns",
        ),
        (
            format!("t,x,y,z\n{}0.5,0.1,abc,0.3\n", good_rows(3)),
            5,
            "column y: `abc` is not a number",
        ),
        (
            format!("t,x,y,z\n{}0.5,NaN,0.0,0.3\n", good_rows(3)),
            5,
            "column x: `NaN` is not a finite number",
        ),
        (
            format!("t,x,y,z\n{}0.5,0.0,0.0,inf\n", good_rows(3)),
            5,
            "column z: `inf` is not a finite",
        ),
        (
            format!("t,x,y,z\n{}0.01,0.0,0.0,0.0\n", good_rows(3)),
            5,
            "t = 0.01 does not increase",
        ),
        (
            format!("t,x,y,z\n{}0.02,0.0,0.0,0.0\n", good_rows(3)),
            5,
            "does not increase",
        ),
        (
            format!("t,x,y,z\n{}", good_rows(4)),
            5,
            "too few samples: 4",
        ),
    ];
    for (text, line, needle) in cases {
        let (got, shown) = csv_error(&text);
        assert_eq!(got, line, "{shown}");
        assert!(shown.contains(needle), "`{shown}` should say `{needle}`");
    }
}

#[test]
fn a_missing_file_names_the_path() {
    let e = Trajectory::read_csv(std::path::Path::new("no/such/demo.csv")).expect_err("missing");
    assert!(matches!(e, Error::Io { .. }));
    assert!(e.to_string().starts_with("no/such/demo.csv: "), "{e}");
}

fn small_dmp() -> SliceDmp {
    let demos = generate_demos(&TeachingStyle::default(), 3, 4);
    let opts = FitOptions {
        gaussians: 5,
        ..FitOptions::default()
    };
    fit_slice_dmp(&demos, &opts).expect("fit").dmp
}

#[test]
fn a_dmp_file_round_trips_exactly() {
    let dmp = small_dmp();
    let text = dmp.to_ron_string().expect("writes");
    assert!(text.starts_with("// sous slicing DMP (format 1)"));
    let back = SliceDmp::from_ron_str(&text, "s.dmp.ron").expect("reads");
    assert_eq!(back, dmp);
}

#[test]
fn bad_dmp_files_are_refused_with_location() {
    let text = small_dmp().to_ron_string().expect("writes");

    let broken = text.replacen("tau:", "tau: :", 1);
    let e = SliceDmp::from_ron_str(&broken, "s.dmp.ron").expect_err("syntax");
    let line = text
        .lines()
        .position(|l| l.contains("tau:"))
        .expect("tau line")
        + 1;
    assert!(matches!(e, Error::Ron { line: l, .. } if l == line), "{e}");
    assert!(
        e.to_string().starts_with(&format!("s.dmp.ron:{line}:")),
        "{e}"
    );

    let unknown = text.replacen("tau:", "speed: 1.0,\n    tau:", 1);
    let e = SliceDmp::from_ron_str(&unknown, "s.dmp.ron").expect_err("unknown field");
    assert!(matches!(e, Error::Ron { .. }), "{e}");
    assert!(e.to_string().contains("speed"), "{e}");

    let mut dmp = small_dmp();
    dmp.x.weights[1].pop();
    let e = SliceDmp::from_ron_str(&ron_of(&dmp), "s.dmp.ron").expect_err("short row");
    assert!(matches!(e, Error::InvalidFile { .. }), "{e}");
    assert!(
        e.to_string().contains("x: weight row 1 has 5 weights"),
        "{e}"
    );

    let mut dmp = small_dmp();
    dmp.tau = 0.0;
    let e = SliceDmp::from_ron_str(&ron_of(&dmp), "s.dmp.ron").expect_err("tau");
    assert!(
        e.to_string().contains("tau must be a finite number within"),
        "{e}"
    );

    let mut dmp = small_dmp();
    dmp.format = 9;
    let e = SliceDmp::from_ron_str(&ron_of(&dmp), "s.dmp.ron").expect_err("format");
    assert!(e.to_string().contains("format 9 is not supported"), "{e}");
}

/// Serialises without validation, to build files that a loader must refuse.
fn ron_of(dmp: &SliceDmp) -> String {
    ron::ser::to_string(dmp).expect("serialises")
}

/// Every number of a DMP file is finite and in its documented range (RON's `NaN` and `inf` too),
/// and a rollout refuses a step or a stroke count that would allocate without bound, before
/// allocating.
#[test]
fn hostile_dmp_values_and_rollouts_are_refused() {
    let text = small_dmp().to_ron_string().expect("writes");
    let tau_line = text
        .lines()
        .find(|l| l.trim_start().starts_with("tau:"))
        .expect("tau line")
        .to_string();
    for (from, to, says) in [
        (tau_line.as_str(), "    tau: 1e-300,", "tau must be"),
        (tau_line.as_str(), "    tau: NaN,", "tau must be"),
        ("alpha: 25.0,", "alpha: inf,", "alpha must be"),
        ("eps: 1e-8,", "eps: 1e300,", "eps"),
    ] {
        assert!(text.contains(from), "{from}");
        let e = SliceDmp::from_ron_str(&text.replacen(from, to, 1), "s.dmp.ron").expect_err(to);
        assert!(
            matches!(e, Error::InvalidFile { .. }) && e.to_string().contains(says),
            "{to}: {e}"
        );
    }
    let mut dmp = small_dmp();
    dmp.phi.x = 1e300;
    let e = SliceDmp::from_ron_str(&ron_of(&dmp), "s.dmp.ron").expect_err("phi");
    assert!(
        e.to_string().contains("phi must be finite and within"),
        "{e}"
    );
    let mut dmp = small_dmp();
    dmp.z.weights[0][0] = f64::INFINITY;
    assert!(SliceDmp::from_ron_str(&ron_of(&dmp), "s.dmp.ron").is_err());
    let mut dmp = small_dmp();
    dmp.basis.centers = vec![0.5; 1000];
    dmp.basis.widths = vec![1.0; 1000];
    let e = SliceDmp::from_ron_str(&ron_of(&dmp), "s.dmp.ron").expect_err("gaussians");
    assert!(e.to_string().contains("needs 2 to 100 Gaussians"), "{e}");

    let dmp = small_dmp();
    let phi = dmp.phi;
    for (dt, strokes, says) in [
        (1e-300, 2, "dt must be within"),
        (f64::NAN, 1, "dt must be within"),
        (1e-5, u32::MAX, "would be more than"),
    ] {
        let e = sous_slice_dmp::rollout(&dmp, phi, dt, strokes).expect_err("refused");
        assert!(
            e.to_string().contains(says),
            "dt {dt}, {strokes} strokes: {e}"
        );
    }
    assert!(sous_slice_dmp::Basis::kroemer(1_000_000).is_err());
}
