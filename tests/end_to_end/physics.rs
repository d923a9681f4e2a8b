//! The channel against physics: free space, slabs, bodies, reflections, glTF geometry.

use nalgebra::Point3;
use uwb_sim::channel::{Channel, Devices, LinkClass, LinkPoses};
use uwb_sim::rng::stream_rng;
use uwb_sim::scenario::Scenario;
use uwb_sim::world::{Contents, World};

use crate::common::*;

/// An exact channel: the ideal preset without the paper's per-pair errors, so a range is the first
/// path's length plus its physical excess and nothing else.
const EXACT_CHANNEL: &str =
    "\n[channel]\npreset = \"ideal\"\npair_error = { bias_m = [], sd_m = [] }\n";

/// The robot far away so its chassis is out of the way; no body unless the test adds one.
const BASE: &str = r#"
[robot]
chassis_m = [0.01, 0.01, 0.01]
path = { kind = "static", position = [-500.0, -500.0] }
"#;

fn person(x: f64, y: f64, body: bool) -> String {
    format!("[person]\nhas_body = {body}\npath = {{ kind = \"static\", position = [{x}, {y}] }}\n")
}

/// One exchange between an anchor at `a` and a tag at `t` (antennas facing each other).
fn exchange(
    scenario: &Scenario,
    contents: Contents,
    a: [f64; 3],
    t: [f64; 3],
) -> uwb_sim::channel::LinkOutcome {
    let world = World::build_with(scenario, contents).unwrap();
    let c = &scenario.config;
    let mut channel = Channel::for_scenario(c);
    let mut rng = stream_rng(3, 0, 0);
    let mut devices = Devices::draw(channel.params(), 4, &mut rng);
    let poses = LinkPoses::facing(Point3::from(a), Point3::from(t));
    channel.exchange(&world, 0, &poses, 0.1, &mut devices, &mut rng)
}

#[test]
fn an_empty_world_has_only_los_links() {
    let s = scenario(&format!("{BASE}{}{EXACT_CHANNEL}", person(0.0, 0.0, false)));
    let world = World::build(&s).unwrap();
    let mut crossings = Vec::new();
    let mut rng = stream_rng(5, 0, 0);
    for _ in 0..200 {
        use rand::Rng;
        let a = [
            rng.random_range(-20.0..20.0),
            rng.random_range(-20.0..20.0),
            rng.random_range(0.1..2.5),
        ];
        let t = [
            rng.random_range(-20.0..20.0),
            rng.random_range(-20.0..20.0),
            rng.random_range(0.1..2.5),
        ];
        world.trace(&Point3::from(a), &Point3::from(t), &mut crossings);
        assert!(crossings.is_empty());
        let o = exchange(&s, Contents::Everything, a, t);
        assert_eq!(o.class, LinkClass::Los);
        // exact channel: the range is the distance
        assert!((o.range_m.unwrap() - o.true_range_m).abs() < 1e-9, "{o:?}");
    }
}

/// A slab of thickness t and permittivity εr delays the first path by t·(√εr − 1) head on, and by
/// t·(√(εr − sin²θ) − cos θ) at incidence θ: the path refracted at both faces (Snell), which the
/// straight chord t/cos θ · (√εr − 1) overstates.
#[test]
fn a_slab_delays_by_thickness_times_sqrt_eps_minus_one() {
    for (thickness, eps) in [(0.10f64, 5.24f64), (0.25, 2.7), (0.012, 6.3)] {
        let s = scenario(&format!(
            "{BASE}{}{EXACT_CHANNEL}[materials.slab]\npermittivity = {eps}\n\n[[obstacles]]\nshape = \"box\"\ncenter = [2.0, 0.0, 1.0]\nsize_m = [{thickness}, 4.0, 2.0]\nmaterial = \"slab\"\n",
            person(0.0, 0.0, false)
        ));
        let o = exchange(&s, Contents::Everything, [0.0, 0.0, 1.0], [5.0, 0.0, 1.0]);
        let expected = thickness * (eps.sqrt() - 1.0);
        assert_eq!(o.class, LinkClass::SoftNlos);
        assert!(
            (o.components.penetration_m - expected).abs() < 1e-9,
            "{} vs {expected}",
            o.components.penetration_m
        );
        assert!((o.range_m.unwrap() - 5.0 - expected).abs() < 1e-9);
        assert_eq!(o.crossed.len(), 1);
        assert!((o.crossed[0].1 - thickness).abs() < 1e-9);
        // Oblique crossing at 45°: sin²θ = ½, cos θ = 1/√2.
        let o = exchange(&s, Contents::Everything, [0.0, -2.0, 1.0], [4.0, 2.0, 1.0]);
        let refracted = thickness * ((eps - 0.5).sqrt() - 0.5f64.sqrt());
        assert!(
            (o.components.penetration_m - refracted).abs() < 1e-9,
            "{} vs {refracted}",
            o.components.penetration_m
        );
        let chord = thickness * 2f64.sqrt() * (eps.sqrt() - 1.0);
        assert!(chord > refracted);
    }
}

/// A person standing between anchor and tag blocks the link; stepping aside clears it. The excess is at
/// least the geometric creeping detour around a 0.16 m torso.
#[test]
fn a_person_between_blocks_and_stepping_aside_clears() {
    let a = [0.0, 0.0, 1.0];
    let t = [4.0, 0.0, 1.0];
    let blocked = scenario(&format!("{BASE}{}{EXACT_CHANNEL}", person(2.0, 0.0, true)));
    let o = exchange(&blocked, Contents::Everything, a, t);
    assert_eq!(o.class, LinkClass::BodyBlocked);
    // shortest path around a disc of r = 0.16 between points 2 m either side of its centre
    let r: f64 = 0.16;
    let d: f64 = 2.0;
    let detour =
        2.0 * (d * d - r * r).sqrt() + r * (std::f64::consts::PI - 2.0 * (r / d).acos()) - 2.0 * d;
    assert!(
        o.components.body_m >= detour - 1e-9,
        "{} < {detour}",
        o.components.body_m
    );
    assert!((o.range_m.unwrap() - 4.0 - o.components.body_m).abs() < 1e-9);

    let aside = scenario(&format!("{BASE}{}{EXACT_CHANNEL}", person(2.0, 1.0, true)));
    let o = exchange(&aside, Contents::Everything, a, t);
    assert_eq!(o.class, LinkClass::Los);
    assert!((o.range_m.unwrap() - 4.0).abs() < 1e-9);
}

/// A metal plate blocks the direct path; the first detected path reflects off a concrete wall 0.5 m to
/// the side, and its excess is what the image method gives: √(L² + (2w)²) − L. (The path around the
/// plate's edge would arrive first; diffraction is off to see the reflection alone.)
#[test]
fn a_wall_reflection_has_the_image_method_excess() {
    let s = scenario(&format!(
        "{BASE}{}{EXACT_CHANNEL}diffraction = false\n[[obstacles]]\nshape = \"box\"\nname = \"plate\"\ncenter = [3.0, 0.0, 1.5]\nsize_m = [0.05, 0.6, 3.0]\nmaterial = \"metal\"\n\n[[obstacles]]\nshape = \"box\"\nname = \"wall\"\ncenter = [3.0, 0.6, 1.5]\nsize_m = [10.0, 0.2, 3.0]\nmaterial = \"concrete\"\n",
        person(0.0, -3.0, false)
    ));
    let o = exchange(&s, Contents::Everything, [0.0, 0.0, 1.0], [6.0, 0.0, 1.0]);
    assert_eq!(o.class, LinkClass::HardNlos);
    let (l, w) = (6.0f64, 0.5f64);
    let expected = (l * l + (2.0 * w).powi(2)).sqrt() - l;
    assert!(
        (o.components.reflection_m - expected).abs() < 1e-9,
        "{} vs {expected}",
        o.components.reflection_m
    );
    assert!((o.range_m.unwrap() - o.true_range_m - expected).abs() < 1e-9);
}

/// ITU-R P.526-16 Eq. (31), written out here apart from the code's.
fn knife_edge_db(nu: f64) -> f64 {
    6.9 + 20.0 * (((nu - 0.1) * (nu - 0.1) + 1.0).sqrt() + nu - 0.1).log10()
}

/// A 1 m deep metal block whose edge the direct path passes inside: the first path bends around its two
/// corners (the shortest way: around the near side, or over the top of a low block), arriving by the
/// geometric edge path's excess, and weakened by the knife-edge loss of Bullington's edge, where the
/// legs from the ends meet. Nothing else is in the world, so the reflections off the far walls that
/// would otherwise be the first path are absent and only the block's own faces could reflect.
#[test]
fn a_link_past_a_metal_blocks_edge_bends_around_it() {
    let lambda: f64 = 299_792_458.0 / 6.4896e9;
    // (block centre, size, bend points' offset from the link, which way)
    let cases = [
        ([3.0, -0.3, 1.0], [1.0, 1.0, 2.0], 0.2f64, "around its side"),
        ([3.0, 0.0, 0.55], [1.0, 4.0, 1.1], 0.1, "over its top"),
    ];
    for (centre, size, offset, way) in cases {
        let s = scenario(&format!(
            "{BASE}{}{EXACT_CHANNEL}\n[[obstacles]]\nshape = \"box\"\nname = \"block\"\ncenter = {centre:?}\nsize_m = {size:?}\nmaterial = \"metal\"\n",
            person(0.0, -3.0, false)
        ));
        let o = exchange(&s, Contents::Everything, [0.0, 0.0, 1.0], [6.0, 0.0, 1.0]);
        assert_eq!(o.class, LinkClass::Diffracted, "{way}: {o:?}");
        // Legs of 2.5 m to the near corner and from the far one, offset by `offset`, 1 m between.
        let path = 2.0 * (2.5f64 * 2.5 + offset * offset).sqrt() + 1.0;
        let excess = path - 6.0;
        assert!(
            (o.components.diffraction_m - excess).abs() < 1e-6,
            "{way}: {} vs {excess}",
            o.components.diffraction_m
        );
        assert!((o.range_m.unwrap() - o.true_range_m - excess).abs() < 1e-6);
        // The legs meet 3 m from either end, offset · 3 / 2.5 off the line.
        let h = offset * 3.0 / 2.5;
        let nu = h * (2.0 / lambda * (1.0 / 3.0 + 1.0 / 3.0)).sqrt();
        let budget = Channel::for_scenario(&s.config).params().link_budget;
        let free_dbm = budget.tx_power_dbm
            - budget.los_path_loss.reference_loss_db
            - 10.0 * budget.los_path_loss.exponent * path.log10();
        let loss_db = free_dbm - o.first_path_power_dbm;
        assert!(
            (loss_db - knife_edge_db(nu)).abs() < 1e-6,
            "{way}: {loss_db} dB vs J({nu}) = {}",
            knife_edge_db(nu)
        );
        // And within 3 dB of a single knife-edge with the same excess path: ν = 2 √(Δ/λ).
        assert!((loss_db - knife_edge_db(2.0 * (excess / lambda).sqrt())).abs() < 3.0);
    }
}

/// The glTF cube (1 m cube scaled by 2 at glTF (1, 2, 3), Y up) occupies x ∈ [0, 2], y ∈ [−4, −2],
/// z ∈ [1, 3] in uwbsim's Z-up frame: a ray along x at y = −3, z = 2 enters at x = 0 and leaves at 2.
#[test]
fn a_gltf_cube_has_the_expected_collider_bounds() {
    let dir = temp_dir("gltf");
    std::fs::copy(
        repo().join("tests/fixtures/gltf/cube.gltf"),
        dir.join("cube.gltf"),
    )
    .unwrap();
    let s = scenario_in(
        &dir,
        "cube.toml",
        &format!("{BASE}{}\n[[obstacles]]\nshape = \"gltf\"\nfile = \"cube.gltf\"\nmaterial = \"wood\"\n", person(0.0, 10.0, false)),
    )
    .unwrap();
    let world = World::build(&s).unwrap();
    let mut crossings = Vec::new();
    world.trace(
        &Point3::new(-5.0, -3.0, 2.0),
        &Point3::new(5.0, -3.0, 2.0),
        &mut crossings,
    );
    assert_eq!(crossings.len(), 1, "{crossings:?}");
    assert!(
        (crossings[0].entry_m - 5.0).abs() < 1e-9 && (crossings[0].exit_m - 7.0).abs() < 1e-9,
        "{crossings:?}"
    );
    for (from, to, entry, exit) in [
        ([1.0, -10.0, 2.0], [1.0, 10.0, 2.0], 6.0, 8.0), // y ∈ [−4, −2]
        ([1.0, -3.0, -5.0], [1.0, -3.0, 5.0], 6.0, 8.0), // z ∈ [1, 3]
    ] {
        world.trace(&Point3::from(from), &Point3::from(to), &mut crossings);
        assert_eq!(crossings.len(), 1);
        assert!(
            (crossings[0].entry_m - entry).abs() < 1e-9
                && (crossings[0].exit_m - exit).abs() < 1e-9,
            "{crossings:?}"
        );
    }
    // just outside the bounds: nothing
    world.trace(
        &Point3::new(-5.0, -1.99, 2.0),
        &Point3::new(5.0, -1.99, 2.0),
        &mut crossings,
    );
    assert!(crossings.is_empty());
}

/// The warehouse racks are metal: a link through a rack row is hard NLOS, or lost.
#[test]
fn warehouse_racks_block_links() {
    let s = Scenario::load(&repo().join("worlds/warehouse.toml")).unwrap();
    let world = World::build(&s).unwrap();
    let mut crossings = Vec::new();
    // across the rack rows at shelf height
    world.trace(
        &Point3::new(6.0, -1.0, 1.0),
        &Point3::new(6.0, 22.0, 1.0),
        &mut crossings,
    );
    assert!(!crossings.is_empty());
    assert!(crossings.iter().all(|c| {
        world
            .material(world.objects()[c.object as usize].material)
            .opaque
    }));
}

#[test]
fn a_scatter_places_count_boxes_inside_its_region_from_its_seed() {
    let world = |seed: u64| {
        let s = crate::common::scenario(&format!(
            "duration_s = 1.0\n[robot]\npath = {{ kind = \"static\", position = [-50.0, 0.0] }}\n[person]\nhas_body = false\npath = {{ kind = \"static\", position = [-48.0, 0.0] }}\n[[obstacles]]\nshape = \"scatter\"\ncount = 50\nregion = {{ min = [0.0, -2.0], max = [10.0, 3.0] }}\nsize_m = [1.0, 0.5, 2.0]\nmaterial = \"metal\"\nseed = {seed}\n"
        ));
        uwb_sim::world::World::build(&s).unwrap()
    };
    let centres = |w: &uwb_sim::world::World| -> Vec<[f64; 3]> {
        w.colliders_where(|o| matches!(o.kind, uwb_sim::world::ObjectKind::Obstacle(_)))
            .iter()
            .map(|c| {
                let t = c.world_from_shape.translation.vector;
                [t.x, t.y, t.z]
            })
            .collect()
    };
    let a = centres(&world(4));
    assert_eq!(a.len(), 50);
    for c in &a {
        assert!(
            (0.0..=10.0).contains(&c[0]) && (-2.0..=3.0).contains(&c[1]),
            "{c:?}"
        );
        assert!(
            (c[2] - 1.0).abs() < 1e-12,
            "boxes stand on the floor: {c:?}"
        );
    }
    assert_eq!(a, centres(&world(4)));
    assert_ne!(a, centres(&world(5)));
}

#[test]
fn a_radio_too_weak_to_range_at_1_m_runs_uncalibrated_and_says_so() {
    // −14.3 dBm out, 40 dB lost at 1 m (free space at 6.5 GHz is 48.7 dB), and a receiver that needs
    // 0 dBm: no exchange ever succeeds, so the calibration points get no fixes.
    let dir = crate::common::temp_dir("uncalibrated");
    let world = std::fs::read_to_string(crate::common::repo().join("worlds/hall_follow.toml"))
        .unwrap()
        .replace(
            "[person]",
            "[channel]\nlink_budget = { channel = 5, prf = 64, tx_power_dbm = -14.3, los_path_loss = { reference_loss_db = 40.0, exponent = 2.0 }, sensitivity_dbm = 0.0 }\n\n[person]",
        );
    let path = dir.join("deaf.toml");
    std::fs::write(&path, world).unwrap();
    let out = crate::uwbsim(&[
        "run",
        path.to_str().unwrap(),
        "--duration",
        "5",
        "--no-record",
    ])
    .unwrap();
    assert!(out.contains("initial calibration failed"), "{out}");
    assert!(out.contains("100.0 % lost"), "{out}");
}

/// The poses of every anchor's link at the last update of a run `duration_s` long, and the run's
/// world at that instant.
fn still_links(world_file: &str, duration_s: f64) -> (uwb_sim::run::Simulation, Vec<LinkPoses>) {
    struct Poses(Vec<LinkPoses>);
    impl uwb_sim::run::Observer for Poses {
        fn link(&mut self, l: &uwb_sim::channel::LinkOutcome, p: &LinkPoses) {
            if self.0.len() <= l.anchor {
                self.0.resize(l.anchor + 1, *p);
            }
            self.0[l.anchor] = *p;
        }
        fn update(&mut self, _: &uwb_sim::run::UpdateResult, _: &World) {}
    }
    let s = Scenario::load(&repo().join("worlds").join(world_file)).unwrap();
    let mut sim = uwb_sim::run::Simulation::new(&s, 1).unwrap();
    let mut poses = Poses(Vec::new());
    sim.run(duration_s, &mut poses);
    (sim, poses.0)
}

/// A link held still (the world's state and both poses the same to the bit, as for the calibration's
/// tag) is evaluated once and then repeated: every outcome is the one a fresh channel gives, with the
/// same draws on the stream, whatever the link's class (repeated or not).
#[test]
fn a_link_held_still_gives_what_fresh_evaluations_give() {
    let mut classes = std::collections::BTreeSet::new();
    for (world_file, at_s) in [
        ("warehouse.toml", 5.0),
        ("warehouse.toml", 27.0),
        ("warehouse.toml", 16.5),
        ("office.toml", 18.9),
        ("hall_follow.toml", 10.0),
        ("crowd.toml", 6.0),
    ] {
        let (sim, poses) = still_links(world_file, at_s);
        let s = sim.scenario();
        let mut kept = Channel::for_scenario(&s.config);
        let draw = || {
            let mut rng = stream_rng(1, 0, 1);
            let devices = Devices::draw(kept.params(), poses.len(), &mut rng);
            (rng, devices)
        };
        let ((mut rng_kept, mut dev_kept), (mut rng_fresh, mut dev_fresh)) = (draw(), draw());
        for k in 0..30 {
            for (i, p) in poses.iter().enumerate() {
                let t = at_s + 0.01 * k as f64;
                let again = kept.exchange(sim.world(), i, p, t, &mut dev_kept, &mut rng_kept);
                let fresh = Channel::for_scenario(&s.config).exchange(
                    sim.world(),
                    i,
                    p,
                    t,
                    &mut dev_fresh,
                    &mut rng_fresh,
                );
                assert_eq!(
                    again, fresh,
                    "{world_file} at {at_s} s, exchange {k}, anchor {i}"
                );
                classes.insert(fresh.class);
            }
        }
    }
    for class in [
        LinkClass::Los,
        LinkClass::SoftNlos,
        LinkClass::BodyBlocked,
        LinkClass::HardNlos,
        LinkClass::Lost,
    ] {
        assert!(classes.contains(&class), "{class:?} not met: {classes:?}");
    }
}

/// Γ_TM (re, im) of a wave in the plane of incidence (upright antennas over a floor) meeting a
/// material of permittivity ε' − jε'' at incidence cos θ: Γ = (η cos θ − √(η − sin²θ)) /
/// (η cos θ + √(η − sin²θ)), ITU-R P.2040 Eq. (31b), in complex arithmetic written out here.
fn gamma_tm(cos: f64, re: f64, im: f64) -> (f64, f64) {
    fresnel_ratio((re * cos, -im * cos), cos, re, im)
}

/// Γ_TE (re, im) of a wave whose E-field is normal to the plane of incidence (upright antennas off a
/// wall): Γ = (cos θ − √(η − sin²θ)) / (cos θ + √(η − sin²θ)), ITU-R P.2040 Eq. (31a), written out.
fn gamma_te(cos: f64, re: f64, im: f64) -> (f64, f64) {
    fresnel_ratio((cos, 0.0), cos, re, im)
}

/// (x − √(η − sin²θ)) / (x + √(η − sin²θ)) for complex x, η = re − j·im, the principal root.
fn fresnel_ratio((x_re, x_im): (f64, f64), cos: f64, re: f64, im: f64) -> (f64, f64) {
    // √(a − jb) for the principal root: (p, −q) with p = √((|z| + a)/2), q = √((|z| − a)/2).
    let (a, b) = (re - (1.0 - cos * cos), im);
    let m = (a * a + b * b).sqrt();
    let (p, q) = (((m + a) / 2.0).sqrt(), -((m - a) / 2.0).sqrt());
    let (num_re, num_im) = (x_re - p, x_im - q);
    let (den_re, den_im) = (x_re + p, x_im + q);
    let den2 = den_re * den_re + den_im * den_im;
    (
        (num_re * den_re + num_im * den_im) / den2,
        (num_im * den_re - num_re * den_im) / den2,
    )
}

fn gamma_tm_squared(cos: f64, re: f64, im: f64) -> f64 {
    let (g_re, g_im) = gamma_tm(cos, re, im);
    g_re * g_re + g_im * g_im
}

/// ε'' of ITU-R P.2040 concrete (σ = 0.0462·f^0.7822 S/m, f in GHz) at `f` Hz: σ / (2π f ε0).
fn concrete_eps_im(f: f64) -> f64 {
    let sigma = 0.0462 * (f / 1e9f64).powf(0.7822);
    sigma / (2.0 * std::f64::consts::PI * f * 8.854_187_812_8e-12)
}

/// Over a concrete floor (ITU-R P.2040: εr' = 5.24, σ = 0.0462·f^0.7822 S/m at f = 6.4896 GHz) with
/// isotropic upright antennas, the levels are the direct path and the image path summed in power, the
/// bounce reflected with the TM Fresnel coefficient at its angle: apart in RX only when the bounce
/// arrives more than c/B (0.60 m at 499.2 MHz) after the direct path, in FP too when it does not.
#[test]
fn the_levels_sum_the_direct_path_and_the_floor_bounce() {
    let s = scenario(&format!("{BASE}{}{EXACT_CHANNEL}", person(0.0, 0.0, false)));
    let eps_im = concrete_eps_im(6.4896e9);
    let resolution_m = 299_792_458.0 / 499.2e6;
    let budget = Channel::for_scenario(&s.config).params().link_budget;
    let exponent = budget.los_path_loss.exponent;
    for h in [0.3, 1.2] {
        let (a, t) = ([0.0, 0.0, h], [3.0, 0.0, h]);
        let o = exchange(&s, Contents::Everything, a, t);
        let levels = o.levels.expect("a LOS link reports its levels");
        let image = (9.0 + 4.0 * h * h).sqrt();
        // Log-distance loss of exponent n: power ∝ Γ²/Lⁿ, relative to the direct path's 1/dⁿ; the
        // image path meets the floor at cos θ = 2h / L.
        let gamma2 = gamma_tm_squared(2.0 * h / image, 5.24, eps_im);
        let bounce = gamma2 * (3.0 / image).powf(exponent);
        let together = 10.0 * (1.0 + bounce).log10();
        if image - 3.0 > resolution_m {
            assert!(
                (levels.gap_db() - together).abs() < 1e-9,
                "h {h}: {levels:?}"
            );
        } else {
            assert!(levels.gap_db().abs() < 1e-12, "h {h}: {levels:?}");
        }
        // FP of the resolved case is the direct path alone: P_t − PL0 − 10·n·log10(3 m), 0 dBi
        // antennas.
        if image - 3.0 > resolution_m {
            let direct_dbm = budget.tx_power_dbm
                - budget.los_path_loss.reference_loss_db
                - 10.0 * exponent * 3f64.log10();
            assert!((levels.fp_dbm - direct_dbm).abs() < 1e-9, "{levels:?}");
        }
    }
}

/// With the CIR on, the floor bounce adds to the direct path in amplitude and phase, as the two-ray
/// model has it: relative to the direct path alone the received power is
/// |1 + Γ_TM·(D/L)^(n/2)·e^(−j2π(L − D)/λ)|² (D direct, L image path, n the budget's exponent), so with
/// Γ → −1 near grazing the first null falls where L − D ≈ λ, at d ≈ 2·h_a·h_t/λ = 21.6 m for antennas
/// 0.5 m and 1.0 m high at 6.4896 GHz (the dips the Hanyang static logs show near there). Over
/// 19.5–28 m the chip's RX level (under its gain control's compression) follows that curve, relative to
/// 28 m, within 1.5 dB, and its lowest point is the curve's.
#[test]
fn the_cir_has_the_two_ray_nulls_of_a_floor_bounce() {
    let s = scenario(&format!(
        "{BASE}{}[channel]\npreset = \"dw1000\"\n[channel.cir]\nenvironment = \"open_outdoor\"\n",
        person(-60.0, 0.0, false)
    ));
    let eps_im = concrete_eps_im(6.4896e9);
    let (h_a, h_t) = (0.5, 1.0);
    assert_two_ray_nulls(
        &s,
        &|d| LinkPoses::facing(Point3::new(0.0, 0.0, h_a), Point3::new(d, 0.0, h_t)),
        (h_a, h_t),
        &|cos| gamma_tm(cos, 5.24, eps_im),
    );
}

/// The same off a concrete wall, met in TE by upright antennas (Γ_TE → −1 at grazing too): both
/// antennas 6 m up (the floor bounce then arrives 12 ns late, near Brewster's angle, and weak),
/// 0.5 m and 1.0 m from the wall's face, so its first null falls at 21.6 m as the floor's did.
#[test]
fn the_cir_has_the_two_ray_nulls_of_a_wall_bounce() {
    let s = scenario(&format!(
        "{BASE}{}[channel]\npreset = \"dw1000\"\n[channel.cir]\nenvironment = \"open_outdoor\"\n\n[[obstacles]]\nshape = \"box\"\nname = \"wall\"\ncenter = [25.0, 0.85, 7.0]\nsize_m = [70.0, 0.2, 14.0]\nmaterial = \"concrete\"\n",
        person(-60.0, 0.0, false)
    ));
    // A TE bounce cancels more deeply than the floor's TM one: a receiver 17 dB more sensitive keeps
    // the null's packets, so its depth can be read.
    let mut s = s;
    let budget = Channel::for_scenario(&s.config).params().link_budget;
    s.config.channel.link_budget = Some(uwb_sim::channel::link_budget::LinkBudget {
        sensitivity_dbm: budget.sensitivity_dbm - 17.0,
        ..budget
    });
    let eps_im = concrete_eps_im(6.4896e9);
    let (face_y, h) = (0.75, 6.0);
    let (w_a, w_t) = (0.5, 1.0);
    assert_two_ray_nulls(
        &s,
        &|d| {
            LinkPoses::facing(
                Point3::new(0.0, face_y - w_a, h),
                Point3::new(d, face_y - w_t, h),
            )
        },
        (w_a, w_t),
        &|cos| gamma_te(cos, 5.24, eps_im),
    );
}

/// Over 19.5–28 m the chip's RX level (the accumulator's energy), relative to 28 m, follows the
/// two-ray energy of a reflector `offsets` (anchor, tag) from the antennas with coefficient
/// `gamma(cos θ)` within 1.5 dB, and its lowest point is the curve's within 0.5 m. Two copies of one
/// pulse, the second ρ = Γ·(D/L)^(n/2)·e^(−j2π(L − D)/λ) times the first and τ = (L − D)/c later, hold
/// (1 + |ρ|² + 2 Re ρ·R(τ)) times the first's energy over Dⁿ (D the direct path, L the image path, n
/// the budget's exponent, R the pulse's normalised autocorrelation): the narrowband two-ray curve
/// where R ≈ 1, with its nulls filled in by the 0.15 ns between the copies.
fn assert_two_ray_nulls(
    s: &Scenario,
    poses: &dyn Fn(f64) -> LinkPoses,
    (w_a, w_t): (f64, f64),
    gamma: &dyn Fn(f64) -> (f64, f64),
) {
    let world = World::build(s).unwrap();
    let exponent = Channel::for_scenario(&s.config)
        .params()
        .link_budget
        .los_path_loss
        .exponent;
    let lambda = 299_792_458.0 / 6.4896e9;
    // The pulse's power spectrum is Gaussian, 10 dB down at ±B/2 (B = 499.2 MHz): its SD is
    // B / (2·√(2 ln 10)), and the pulse's autocorrelation at τ is exp(−2π²·SD²·τ²).
    let spectral_sd_hz = 499.2e6 / (2.0 * (2.0 * 10f64.ln()).sqrt());
    let two_ray_db = |d: f64| {
        let direct = (d * d + (w_t - w_a) * (w_t - w_a)).sqrt();
        let image = (d * d + (w_t + w_a) * (w_t + w_a)).sqrt();
        let (g_re, g_im) = gamma((w_a + w_t) / image);
        let ratio = (direct / image).powf(exponent / 2.0);
        let phase = -2.0 * std::f64::consts::PI * (image - direct) / lambda;
        // ρ = Γ·(D/L)^(n/2)·e^(jφ); the pulses overlap by their autocorrelation at the delay τ.
        let (rho_re, rho_im) = (
            ratio * (g_re * phase.cos() - g_im * phase.sin()),
            ratio * (g_re * phase.sin() + g_im * phase.cos()),
        );
        let tau = (image - direct) / 299_792_458.0;
        let overlap = (-2.0 * (std::f64::consts::PI * spectral_sd_hz * tau).powi(2)).exp();
        let energy = 1.0 + rho_re * rho_re + rho_im * rho_im + 2.0 * rho_re * overlap;
        10.0 * energy.log10() - 10.0 * exponent * direct.log10()
    };
    let rx_db = |d: f64, stream: u64| {
        let mut channel = Channel::for_scenario(&s.config);
        let mut rng = stream_rng(5, 0, stream);
        let mut devices = Devices::draw(channel.params(), 1, &mut rng);
        let poses = poses(d);
        let mut rx: Vec<f64> = (0..40)
            .filter_map(|k| {
                let o = channel.exchange(&world, 0, &poses, 0.1 * k as f64, &mut devices, &mut rng);
                o.levels.map(|l| l.rx_dbm)
            })
            .collect();
        assert!(rx.len() >= 30, "{d} m: {} of 40 received", rx.len());
        uwb_localize::math::median(&mut rx).unwrap()
    };
    let distances: Vec<f64> = (0..=34).map(|i| 19.5 + 0.25 * i as f64).collect();
    let simulated: Vec<f64> = (0..distances.len() as u64)
        .map(|i| rx_db(distances[i as usize], i))
        .collect();
    let (sim_ref, model_ref) = (simulated[distances.len() - 1], two_ray_db(28.0));
    for (d, rx) in distances.iter().zip(&simulated) {
        let (sim, model) = (rx - sim_ref, two_ray_db(*d) - model_ref);
        assert!(
            (sim - model).abs() < 1.5,
            "{d} m: {sim:.2} dB against the two-ray {model:.2} dB"
        );
    }
    let lowest = |v: &dyn Fn(usize) -> f64| {
        (0..distances.len())
            .min_by(|&i, &j| v(i).total_cmp(&v(j)))
            .map(|i| distances[i])
            .unwrap()
    };
    let (sim_null, model_null) = (
        lowest(&|i| simulated[i]),
        lowest(&|i| two_ray_db(distances[i])),
    );
    assert!(
        (sim_null - model_null).abs() <= 0.5,
        "null at {sim_null} m, two-ray {model_null} m"
    );
}

/// What APS006 reads from RX − FP (under 6 dB likely LOS, over 10 dB likely NLOS), in a closed room
/// whose diffuse field the channel adds: the default world's LOS links stay under 6 dB, the links behind
/// the walker's body have their first path 6–20 dB down while the room's energy stays, so they no
/// longer read as LOS.
#[test]
fn body_blocked_links_show_the_gap_aps006_reads_as_nlos() {
    struct Gaps(Vec<(LinkClass, f64)>);
    impl uwb_sim::run::Observer for Gaps {
        fn link(&mut self, l: &uwb_sim::channel::LinkOutcome, _: &LinkPoses) {
            if let Some(levels) = l.levels {
                assert!(levels.rx_dbm >= levels.fp_dbm, "{l:?}");
                self.0.push((l.class, levels.gap_db()));
            }
        }
        fn update(&mut self, _: &uwb_sim::run::UpdateResult, _: &World) {}
    }
    let s = Scenario::load(&repo().join("worlds").join("hall_follow.toml")).unwrap();
    let mut sim = uwb_sim::run::Simulation::new(&s, 1).unwrap();
    let mut gaps = Gaps(Vec::new());
    sim.run(40.0, &mut gaps);
    let median = |class: LinkClass| {
        let mut g: Vec<f64> = gaps
            .0
            .iter()
            .filter(|(c, _)| *c == class)
            .map(|x| x.1)
            .collect();
        assert!(g.len() > 100, "{class:?}: {} links", g.len());
        g.sort_by(f64::total_cmp);
        g[g.len() / 2]
    };
    let (los, body) = (median(LinkClass::Los), median(LinkClass::BodyBlocked));
    assert!(los < 6.0, "LOS median gap {los} dB");
    assert!(
        body > 6.0 && body > los + 3.0,
        "body-blocked median gap {body} dB (LOS {los})"
    );
}

/// With the CIR on, the chip's RX − FP gap tells the link classes apart as Decawave's APS006 reads
/// it: LOS links under its 6 dB mark of likely LOS, body-blocked ones beyond it, more than 3 dB
/// over LOS (office, seed 1, 30 s: medians per class; the body-blocked median, 9.3 dB, lies short of
/// APS006's 10 dB mark of likely NLOS).
#[test]
fn the_cir_levels_gap_follows_aps006() {
    let dir = temp_dir("cir-gap");
    let path = dir.join("cir.csv");
    crate::uwbsim(&[
        "run",
        repo().join("worlds/office.toml").to_str().unwrap(),
        "--duration",
        "30",
        "--cir",
        path.to_str().unwrap(),
        "--no-record",
    ])
    .unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (class, rx, fp) = (col("link_class"), col("rx_dbm"), col("fp_dbm"));
    let mut gaps: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let gap = f[rx].parse::<f64>().unwrap() - f[fp].parse::<f64>().unwrap();
        gaps.entry(f[class].to_string()).or_default().push(gap);
    }
    let mut median = |c: &str| uwb_localize::math::median(gaps.get_mut(c).unwrap()).unwrap();
    let (los, body) = (median("los"), median("body_blocked"));
    assert!(los < 6.0, "LOS median gap {los:.1} dB");
    assert!(
        body > 6.0 && body > los + 3.0,
        "body-blocked median gap {body:.1} dB (LOS {los:.1})"
    );
}

/// Behind a wall every path into the receiver's room crosses it, scattered or not: the CIR's energy
/// after the first path, relative to the first path's, is the same behind 5 cm and 10 cm of
/// concrete (within 1.5 dB), while the first path itself loses what the extra 5 cm cost by ITU-R
/// P.2040 (concrete at 6.5 GHz: 142.6 dB/m, 7.1 dB; the reported first-path levels within 1 dB).
#[test]
fn the_diffuse_tail_crosses_a_wall_with_the_direct_path() {
    let world_with = |wall_m: f64| {
        scenario(&format!(
            "{BASE}{}[channel]\npreset = \"dw1000\"\n[channel.cir]\nenvironment = \"office\"\n\n[[obstacles]]\nshape = \"box\"\nname = \"wall\"\ncenter = [2.0, 0.0, 2.0]\nsize_m = [{wall_m}, 20.0, 4.0]\nmaterial = \"concrete\"\n",
            person(-60.0, 0.0, false)
        ))
    };
    // (first-path energy, energy after it) in the accumulator's units, means over the exchanges,
    // and the mean reported first-path level, dBm.
    let energies = |s: &Scenario| {
        let world = World::build(s).unwrap();
        let mut channel = Channel::for_scenario(&s.config);
        let mut rng = stream_rng(7, 0, 0);
        let mut devices = Devices::draw(channel.params(), 1, &mut rng);
        let poses = LinkPoses::facing(Point3::new(0.0, 0.0, 1.0), Point3::new(4.0, 0.3, 1.0));
        let (mut first, mut after, mut fp_dbm, mut n) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..300 {
            let o = channel.exchange(&world, 0, &poses, 0.1 * k as f64, &mut devices, &mut rng);
            let Some(cir) = o.cir.as_deref() else {
                continue;
            };
            assert_eq!(o.class, LinkClass::SoftNlos);
            let edge = (cir.diagnostics.fp_index - uwb_sim::channel::cir::WINDOW_START as f64)
                .floor() as usize;
            let p = |t: &[f32; 2]| f64::from(t[0]).powi(2) + f64::from(t[1]).powi(2);
            first += cir.taps[edge..edge + 4].iter().map(p).sum::<f64>();
            after += cir.taps[edge + 8..].iter().map(p).sum::<f64>();
            fp_dbm += cir.diagnostics.levels.fp_dbm;
            n += 1.0;
        }
        assert!(n > 250.0, "{n} of 300 received");
        (first / n, after / n, fp_dbm / n)
    };
    let db = |x: f64| 10.0 * x.log10();
    let (thin_first, thin_after, thin_fp) = energies(&world_with(0.05));
    let (thick_first, thick_after, thick_fp) = energies(&world_with(0.1));
    let extra_loss = thin_fp - thick_fp;
    assert!(
        (extra_loss - 142.6 * 0.05).abs() < 1.0,
        "5 cm more concrete cost {extra_loss:.1} dB"
    );
    let (thin_ratio, thick_ratio) = (db(thin_after / thin_first), db(thick_after / thick_first));
    assert!(
        (thin_ratio - thick_ratio).abs() < 1.5,
        "after / first: {thin_ratio:.1} dB behind 5 cm, {thick_ratio:.1} dB behind 10 cm (the first path {extra_loss:.1} dB weaker)"
    );
}
