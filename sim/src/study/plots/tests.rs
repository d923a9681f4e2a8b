//! The plots against what they must show: deterministic bytes, skipped non-finite input, colours kept from figure to figure.

use super::*;

/// A folder under the system temp dir, removed on drop unless `UWBSIM_KEEP_PLOTS` is set.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("uwbsim-plots-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
    fn stem(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("UWBSIM_KEEP_PLOTS").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn series<T: Clone>(method: &str, values: &[T]) -> MethodSeries<T> {
    MethodSeries {
        method: method.to_string(),
        values: values.to_vec(),
    }
}

/// Width and height from the IHDR chunk, which must follow the signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[8..12], &13u32.to_be_bytes(), "IHDR length");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

/// Both files exist; the SVG is an SVG document with `texts` in it; the PNG has `size`.
fn check(paths: &[PathBuf; 2], stem: &Path, size: (u32, u32), texts: &[&str]) {
    assert_eq!(paths[0], with_suffix(stem, "svg"));
    assert_eq!(paths[1], with_suffix(stem, "png"));
    let svg = std::fs::read_to_string(&paths[0]).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
    assert!(svg.trim_end().ends_with("</svg>"));
    assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());
    for t in texts {
        assert!(svg.contains(t), "{t:?} not in {}", paths[0].display());
    }
    let png = std::fs::read(&paths[1]).unwrap();
    assert_eq!(png_size(&png), size);
}

fn bytes(paths: &[PathBuf; 2]) -> [Vec<u8>; 2] {
    [
        std::fs::read(&paths[0]).unwrap(),
        std::fs::read(&paths[1]).unwrap(),
    ]
}

#[test]
fn ecdf_hand_computed() {
    // Sorted 1, 2, 2, 3, 4 (NaN and inf skipped): n = 5.
    let e = ecdf(&[3.0, f64::NAN, 2.0, 1.0, f64::INFINITY, 4.0, 2.0]);
    assert_eq!(e, vec![(1.0, 0.2), (2.0, 0.6), (3.0, 0.8), (4.0, 1.0)]);
    assert!(ecdf(&[]).is_empty());
    assert!(ecdf(&[f64::NAN]).is_empty());
}

#[test]
fn ecdf_half_point() {
    // 1..=100: the first value with fraction ≥ 0.5 is 50, and 95 % is reached at 95.
    let values: Vec<f64> = (1..=100).rev().map(f64::from).collect();
    let e = ecdf(&values);
    let first_at = |p: f64| e.iter().find(|(_, y)| *y >= p - 1e-12).unwrap().0;
    assert_eq!(first_at(0.5), 50.0);
    assert_eq!(first_at(0.95), 95.0);
    assert_eq!(e.len(), 100);
    // The curve the figure draws climbs to 0.5 at 50 as well.
    let figure = CdfFigure::new("t", &[series("a", &values)]);
    let steps = &figure.curves[0].steps;
    let at_half = steps.iter().find(|(_, y)| *y >= 0.5 - 1e-12).unwrap();
    assert_eq!(at_half.0, 50.0);
    assert_eq!(figure.curves[0].p50, Some(50.5));
}

#[test]
fn quantile_interpolates() {
    let v = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(quantile(&v, 0.5), Some(2.5));
    assert_eq!(quantile(&v, 0.0), Some(1.0));
    assert_eq!(quantile(&v, 1.0), Some(4.0));
    assert!((quantile(&v, 0.95).unwrap() - 3.85).abs() < 1e-12);
    assert_eq!(quantile(&[7.0], 0.95), Some(7.0));
    assert_eq!(quantile(&[], 0.5), None);
}

#[test]
fn staircase_and_thinning() {
    let s = steps(&[(1.0, 0.5), (2.0, 1.0)], (0.0, 3.0));
    assert_eq!(
        s,
        vec![
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 0.5),
            (2.0, 0.5),
            (2.0, 1.0),
            (3.0, 1.0)
        ]
    );
    // Cut at the right edge.
    let s = steps(&[(1.0, 0.5), (5.0, 1.0)], (0.0, 3.0));
    assert_eq!(s.last(), Some(&(3.0, 0.5)));
    let t = thin(&(0..10_000).collect::<Vec<_>>(), 100);
    assert_eq!((t.len(), t[0], t[99]), (100, 0, 9999));
    assert!(t.windows(2).all(|w| w[0] < w[1]));
}

#[test]
fn bins_and_widths() {
    assert_eq!(bin_width(0.0, 12.0), 0.5);
    assert_eq!(bin_width(0.0, 30.0), 2.0);
    assert_eq!(bin_width(3.0, 3.0), 0.5);
    assert_eq!(nice_step(0.03), 0.05);
    let b = distance_bins(
        &[
            (0.1, 1.0),
            (0.4, 3.0),
            (0.6, 5.0),
            (f64::NAN, 9.0),
            (0.7, f64::NAN),
        ],
        0.5,
    );
    assert_eq!(b.len(), 2);
    assert_eq!((b[0].centre, b[0].mean), (0.25, 2.0));
    assert!((b[0].p95 - 2.9).abs() < 1e-12);
    assert_eq!((b[1].centre, b[1].mean, b[1].p95), (0.75, 5.0, 5.0));
}

#[test]
fn colours_are_fixed_or_stable() {
    let a = method_colours(["ls", "rwls", "mhb", "proposed", "icf", "radial"].into_iter());
    assert_eq!(a[0], RGBColor(31, 119, 180));
    assert_eq!(a[3], RGBColor(214, 39, 40));
    assert_ne!(a[4], a[5]);
    let b = method_colours(["icf", "proposed"].into_iter());
    assert_eq!((b[0], b[1]), (a[4], a[3]));
    // More names than palette entries: no panic, names keep a colour.
    let many: Vec<String> = (0..25).map(|i| format!("m{i}")).collect();
    assert_eq!(method_colours(many.iter().map(String::as_str)).len(), 25);
}

#[test]
fn equal_scale_keeps_metres_square() {
    let ((x0, x1), (y0, y1)) = equal_scale(((0.0, 10.0), (0.0, 2.0)), (500, 400));
    assert!(((x1 - x0) / 500.0 - (y1 - y0) / 400.0).abs() < 1e-12);
    assert!(x0 < 0.0 && x1 > 10.0 && y0 < 0.0 && y1 > 2.0);
}

#[test]
fn cdf_writes_both_files() {
    let dir = Scratch::new("cdf");
    let stem = dir.stem("cdf.v1");
    // Rayleigh-like errors (quantile function at evenly spaced probabilities), NLOS tails added
    // to the least-squares methods, in scrambled order.
    let errors = |sigma: f64, tail: f64| -> Vec<f64> {
        (0..2000)
            .map(|i| {
                let u = (f64::from((i * 7919) % 2000) + 0.5) / 2000.0;
                let e = sigma * (-2.0 * (1.0 - u).ln()).sqrt();
                if u > 0.9 {
                    e + tail * (u - 0.9) * 10.0
                } else {
                    e
                }
            })
            .collect()
    };
    let s = [
        series("ls", &errors(0.25, 1.2)),
        series("rwls", &errors(0.2, 0.8)),
        series("mhb", &errors(0.22, 0.5)),
        series("proposed", &errors(0.12, 0.1)),
    ];
    let paths = error_cdf(&stem, "Error CDF, office NLOS", &s).unwrap();
    check(
        &paths,
        &stem,
        PLOT_SIZE,
        &[
            "Error CDF, office NLOS",
            "ls",
            "rwls",
            "mhb",
            "proposed",
            "horizontal error (m)",
            "n 2000",
        ],
    );
    // Same input, same bytes.
    let first = bytes(&paths);
    error_cdf(&stem, "Error CDF, office NLOS", &s).unwrap();
    assert_eq!(bytes(&paths), first);
}

#[test]
fn cdf_skips_nan_and_handles_empty() {
    let dir = Scratch::new("cdf-nan");
    let stem = dir.stem("nan");
    let with_nan = [series("mhb", &[0.1, f64::NAN, 0.3, f64::INFINITY, 0.2])];
    let clean = [series("mhb", &[0.1, 0.3, 0.2])];
    let paths = error_cdf(&stem, "NaN", &with_nan).unwrap();
    check(&paths, &stem, PLOT_SIZE, &["mhb", "n 3"]);
    let a = bytes(&paths);
    error_cdf(&stem, "NaN", &clean).unwrap();
    assert_eq!(
        bytes(&paths),
        a,
        "NaN and inf leave the figure as without them"
    );

    let empty = dir.stem("empty");
    let paths = error_cdf(&empty, "Empty", &[]).unwrap();
    check(&paths, &empty, PLOT_SIZE, &["Empty", "no data"]);
    let only_nan = dir.stem("only-nan");
    let paths = error_cdf(&only_nan, "Only NaN", &[series("rwls", &[f64::NAN])]).unwrap();
    check(
        &paths,
        &only_nan,
        PLOT_SIZE,
        &["no data", "rwls", "no finite values"],
    );
}

#[test]
fn cdf_cuts_far_outliers() {
    let dir = Scratch::new("cdf-outlier");
    let stem = dir.stem("outlier");
    let mut v: Vec<f64> = (0..1000).map(|i| f64::from(i) * 0.001).collect();
    v.push(250.0);
    let paths = error_cdf(&stem, "Outlier", &[series("ls", &v)]).unwrap();
    check(&paths, &stem, PLOT_SIZE, &["x axis cut", "250"]);
}

#[test]
fn parameter_numeric_and_categorical() {
    let dir = Scratch::new("param");
    let stem = dir.stem("numeric");
    let rows = |k: f64| -> Vec<(f64, f64, f64, f64)> {
        (0..6)
            .map(|i| {
                let x = f64::from(i) * 0.2;
                let m = 0.1 + k * x;
                (x, m, m - 0.03, m + 0.04)
            })
            .collect()
    };
    let mut holey = rows(0.5);
    holey[2].2 = f64::NAN; // no interval at x = 0.4
    holey[4].1 = f64::NAN; // no row at x = 0.8
    let s = [
        series("ls", &rows(0.9)),
        series("rwls", &holey),
        series("proposed", &rows(0.2)),
    ];
    let paths = error_vs_parameter(&stem, "Error vs NLOS bias", "NLOS bias (m)", None, &s).unwrap();
    check(
        &paths,
        &stem,
        PLOT_SIZE,
        &[
            "Error vs NLOS bias",
            "NLOS bias (m)",
            "ls",
            "rwls",
            "proposed",
        ],
    );

    let stem = dir.stem("categorical");
    let cats: Vec<String> = ["LOS", "wall", "body", "metal"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let c = |m: f64| -> Vec<(f64, f64, f64, f64)> {
        (0..4)
            .map(|i| {
                (
                    f64::from(i),
                    m * f64::from(i + 1),
                    m * f64::from(i + 1) * 0.8,
                    m * f64::from(i + 1) * 1.3,
                )
            })
            .collect()
    };
    let mut bad = c(0.15);
    bad.push((7.0, 1.0, 0.5, 1.5)); // not a category: skipped
    bad.push((1.5, 1.0, 0.5, 1.5)); // not an index: skipped
    let s = [
        series("mhb", &c(0.1)),
        series("proposed", &c(0.05)),
        series("icf", &bad),
    ];
    let paths =
        error_vs_parameter(&stem, "Error per obstacle", "obstacle", Some(&cats), &s).unwrap();
    check(
        &paths,
        &stem,
        PLOT_SIZE,
        &["LOS", "wall", "body", "metal", "mhb", "icf"],
    );

    let stem = dir.stem("empty");
    let paths = error_vs_parameter(&stem, "Nothing", "p", None, &[series("ls", &[])]).unwrap();
    check(&paths, &stem, PLOT_SIZE, &["no data"]);
}

#[test]
fn distance_bins_drawn() {
    let dir = Scratch::new("distance");
    let stem = dir.stem("distance");
    let samples = |k: f64| -> Vec<(f64, f64)> {
        (0..600)
            .map(|i| {
                let d = 0.5 + f64::from(i) * 0.02;
                (d, k * d * (1.0 + 0.5 * (f64::from(i) * 1.7).sin().abs()))
            })
            .collect()
    };
    let mut with_nan = samples(0.02);
    with_nan.push((f64::NAN, 1.0));
    with_nan.push((3.0, f64::INFINITY));
    let s = [series("ls", &samples(0.05)), series("mhb", &with_nan)];
    let paths = error_vs_distance(&stem, "Error vs distance", &s).unwrap();
    check(
        &paths,
        &stem,
        PLOT_SIZE,
        &[
            "Error vs distance",
            "true distance (m)",
            "ls",
            "mhb",
            "n 600",
            "Bins of 0.5 m",
        ],
    );

    let stem = dir.stem("empty");
    let paths = error_vs_distance(&stem, "Nothing", &[]).unwrap();
    check(&paths, &stem, PLOT_SIZE, &["no data"]);
}

#[test]
fn trajectory_drawn() {
    let dir = Scratch::new("trajectory");
    let stem = dir.stem("trajectory");
    let anchors = [(0.0, 0.0), (8.0, 0.0), (8.0, 5.0), (0.0, 5.0)];
    let truth: Vec<(f64, f64)> = (0..200)
        .map(|i| {
            let t = f64::from(i) / 200.0 * std::f64::consts::TAU;
            (4.0 + 2.5 * t.cos(), 2.5 + 1.5 * t.sin())
        })
        .collect();
    let noisy = |amp: f64| -> Vec<(f64, f64)> {
        truth
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| {
                let k = i as f64;
                (x + amp * (k * 1.3).sin(), y + amp * (k * 2.1).cos())
            })
            .collect()
    };
    let mut ls = noisy(0.3);
    ls.push((500.0, -400.0)); // far outside: left out, counted
    ls.push((f64::NAN, 1.0));
    let mut truth_gap = truth.clone();
    truth_gap[100] = (f64::NAN, f64::NAN);
    let s = [
        series("ls", &ls),
        series("mhb", &noisy(0.18)),
        series("proposed", &noisy(0.08)),
    ];
    let paths = trajectory(&stem, "Run 3, office", &anchors, &truth_gap, &s).unwrap();
    check(
        &paths,
        &stem,
        TRAJECTORY_SIZE,
        &[
            "Run 3, office",
            "A0",
            "A3",
            "truth",
            "ls",
            "proposed",
            "1 estimate outside",
        ],
    );

    let stem = dir.stem("empty");
    let paths = trajectory(&stem, "Nothing", &[], &[], &[]).unwrap();
    check(&paths, &stem, TRAJECTORY_SIZE, &["no data"]);
    let stem = dir.stem("estimates-only");
    let paths = trajectory(
        &stem,
        "Estimates",
        &[],
        &[],
        &[series("x", &[(1.0, 1.0), (f64::NAN, 0.0)])],
    )
    .unwrap();
    check(&paths, &stem, TRAJECTORY_SIZE, &["Estimates", "x"]);
}

#[test]
fn hostile_values_do_not_panic() {
    let dir = Scratch::new("hostile");
    let huge = [0.0, 1e308, -1e308, f64::MIN_POSITIVE, -0.0, 5.0, 5.0];
    let paths = error_cdf(
        &dir.stem("cdf"),
        "",
        &[series("", &huge), series("<&>\"'", &[1.0])],
    )
    .unwrap();
    let svg = std::fs::read_to_string(&paths[0]).unwrap();
    assert!(
        svg.contains("&lt;&amp;&gt;&quot;&apos;"),
        "names are escaped"
    );
    let rows: Vec<_> = huge.iter().map(|&v| (v, v, -v, v)).collect();
    error_vs_parameter(&dir.stem("p"), "", "", None, &[series("a", &rows)]).unwrap();
    error_vs_parameter(&dir.stem("c"), "", "", Some(&[]), &[series("a", &rows)]).unwrap();
    let pairs: Vec<_> = huge.iter().map(|&v| (v, v)).collect();
    error_vs_distance(&dir.stem("d"), "", &[series("a", &pairs)]).unwrap();
    error_vs_distance(&dir.stem("d1"), "", &[series("a", &[(2.0, 1.0)])]).unwrap();
    trajectory(&dir.stem("t"), "", &pairs, &pairs, &[series("a", &pairs)]).unwrap();
    trajectory(&dir.stem("t1"), "", &[(1.0, 1.0)], &[], &[]).unwrap();
    let long = "a very long title that goes on and on ".repeat(8);
    let paths = error_cdf(&dir.stem("long"), &long, &[series(&long, &[1.0])]).unwrap();
    let svg = std::fs::read_to_string(&paths[0]).unwrap();
    assert!(svg.contains('…'), "long texts are cut");
}

#[test]
fn unwritable_path_names_the_file() {
    let dir = Scratch::new("unwritable");
    let stem = dir.stem("missing-dir").join("cdf");
    let err = error_cdf(&stem, "x", &[]).unwrap_err();
    assert!(matches!(err, PlotError::Io { .. }));
    assert!(err.to_string().contains("cdf.svg"), "{err}");
}
