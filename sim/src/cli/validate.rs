//! `uwbsim validate`: the channel model against real measured data.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use crate::validate::{default_data_dir, hanyang};

/// Where the Hanyang data come from, printed under their tables.
const HANYANG_DATA: &str =
    "Data: Hanyang University ADIP-lab UWB dataset, doi:10.1038/s41597-025-05887-9, Apache-2.0";

/// Options of `uwbsim validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// The data folder (default: ../shared/data).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Seeded device sets to simulate.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub seeds: u64,
    /// Instead: a Hanyang dynamic case folder (`…/Dynamic_measurements/LOS/Trajectory_A/Case_1`), whose
    /// walk is simulated (`--seeds` runs) and compared with the real ranges by the position errors of
    /// LS and the EKF per 10 m distance band.
    #[arg(long, value_name = "CASE_DIR")]
    pub dynamic: Option<PathBuf>,
    /// With `--dynamic`: fit the preset's antenna-delay offset on this other case of the same devices
    /// (its real against its simulated median range error) instead of using the static data set's.
    #[arg(long, value_name = "CASE_DIR", requires = "dynamic")]
    pub offset_from: Option<PathBuf>,
}

pub(super) fn run(args: &ValidateArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    if let Some(case) = &args.dynamic {
        return dynamic(case, args.offset_from.as_deref(), args.seeds, out);
    }
    let data = args.data.clone().unwrap_or_else(default_data_dir);
    let c = hanyang::compare(&data, args.seeds)?;
    writeln!(
        out,
        "Hanyang static LOS (DWM1001, channel 5, outdoors; tag 1.0 m, anchor 0.5/1.0/2.0 m) vs the dw1000 preset"
    )?;
    writeln!(
        out,
        "{} files, {} ranges ({} rows without a Distance value not used); simulation: {} seeded device sets",
        c.files, c.ranges, c.unusable_rows, c.seeds
    )?;
    writeln!(out, "{HANYANG_DATA}")?;
    writeln!(out)?;
    write!(out, "{}", c.markdown())?;
    writeln!(out)?;
    writeln!(
        out,
        "The bands above are in-sample: the preset was fitted to them. Held out: the preset fitted again the same way on two heights, the third compared"
    )?;
    for held in hanyang::HEIGHTS_M {
        let h = hanyang::held_out(&data, held, args.seeds)?;
        writeln!(out)?;
        writeln!(
            out,
            "anchor at {:.1} m held out; fitted on {}: level at 1 m {:.0} dBm, exponent {:.2}, offset {:+.3} m, jitter {:.3} m",
            h.held_out_m,
            h.fitted_on_m
                .iter()
                .map(|m| format!("{m:.1} m"))
                .collect::<Vec<_>>()
                .join(" and "),
            h.fit.power_at_1m_dbm,
            h.fit.exponent,
            h.fit.offset_m,
            h.fit.jitter_sd_m
        )?;
        writeln!(out)?;
        write!(out, "{}", h.markdown())?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "RX − FP level gap (RSSI(dBm) − RSSI_fp(dBm) of every range), median per band; simulated over the same outdoor floor (LOS only: the data set does not describe its NLOS obstruction)"
    )?;
    writeln!(out)?;
    write!(
        out,
        "{}",
        hanyang::level_gaps(&data, args.seeds)?.markdown()
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "RX level dips of the same LOS files (a file's median RSSI(dBm) {:.0} dB or more under the median of the {} files on either side, and under its neighbours), against the simulated channel impulse response's over the site's open ground (share of its exchanges received) and the two-ray nulls of the floor bounce (tag at {:.1} m)",
        crate::validate::ground_bounce::DIP_DB,
        crate::validate::ground_bounce::TREND_FILES,
        hanyang::TAG_HEIGHT_M
    )?;
    writeln!(out)?;
    write!(
        out,
        "{}",
        crate::validate::ground_bounce::markdown(&crate::validate::ground_bounce::compare(
            &data, args.seeds
        )?)
    )?;
    writeln!(out)?;
    let k = crate::validate::kolakowski::compare(&data, args.seeds)?;
    writeln!(
        out,
        "Kolakowski furnished flat (DW1000 EVK1000; 5 cm concrete walls, furniture) vs the dw1000 preset in"
    )?;
    writeln!(
        out,
        "worlds/validation/kolakowski_flat.toml (transcribed from the data set's floor plan; antennas at 1.2 m)"
    )?;
    writeln!(
        out,
        "Data: M. Kolakowski, UWB CIRs in a furnished apartment, doi:10.5281/zenodo.4742391, CC BY 4.0"
    )?;
    writeln!(out)?;
    write!(out, "{}", crate::validate::kolakowski::markdown(&k))?;
    writeln!(out)?;
    kolakowski_sensitivity(&data, args.seeds, &k, out)?;
    writeln!(out)?;
    let c = crate::validate::kolakowski_cir::compare(
        &data,
        crate::validate::kolakowski::FLAT,
        args.seeds,
    )?;
    writeln!(
        out,
        "The same flat's channel impulse response (the flat's [channel.cir]) against the accumulator dumps"
    )?;
    writeln!(
        out,
        "of results/1.log (LOS), 6.log (NLOS) and 3.log (NDP NLOS), medians per exchange; fitted on 1.log: the dynamic-range floor, the fraction of the first path's peak FP_INDEX is reported at, and the tail's time scale (below)"
    )?;
    writeln!(out)?;
    write!(out, "{}", crate::validate::kolakowski_cir::markdown(&c))?;
    writeln!(out)?;
    writeln!(
        out,
        "The RX − FP level gap of the same exchanges (the logs' RSL − FSL against the simulated chip's), median per exchange; the NLOS logs' over the LOS log's is what their obstructions add (the gaps were not fitted; the fits on 1.log above enter them)"
    )?;
    writeln!(out)?;
    write!(out, "{}", crate::validate::kolakowski_cir::gap_markdown(&c))?;
    writeln!(out)?;
    let fits = crate::validate::kolakowski_cir::fit_tail_time_scale(
        &data,
        crate::validate::kolakowski::FLAT,
        args.seeds,
    )?;
    if let Some(best) = crate::validate::kolakowski_cir::ScaleFit::best(&fits) {
        let published = fits.iter().find(|f| (f.scale - 1.0).abs() < 1e-9);
        writeln!(
            out,
            "The flat's tail_time_scale against results/1.log alone: the simulated mean power-delay profile (taps {}–{} after the edge, each exchange relative to its peak) fits the log's best at {:.2} (RMS {:.2} dB; the published set, 1.00: {})",
            crate::validate::kolakowski_cir::PDP_TAPS.start,
            crate::validate::kolakowski_cir::PDP_TAPS.end - 1,
            best.scale,
            best.misfit_db,
            published.map_or("–".to_string(), |f| format!("{:.2} dB", f.misfit_db)),
        )?;
    }
    Ok(())
}

fn dynamic(
    case: &std::path::Path,
    offset_case: Option<&std::path::Path>,
    seeds: u64,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let c = crate::validate::dynamic::compare_dynamic(case, seeds, offset_case)?;
    writeln!(
        out,
        "Hanyang dynamic {} against its walk simulated in {} ({} runs of {:.0} s)",
        c.case.display(),
        crate::validate::dynamic::WORLD,
        c.seeds,
        c.duration_s
    )?;
    writeln!(
        out,
        "horizontal position error per band of the tag's distance from the array centre; no range or bias calibration on either side"
    )?;
    if c.average_of > 1 {
        writeln!(
            out,
            "each simulated range is the mean of its anchor's last {} exchanges (the world's [ranging] average_of)",
            c.average_of
        )?;
    }
    if let Some(o) = &c.offset {
        writeln!(
            out,
            "antenna-delay offset fitted on {}: its median range error reads {:+.3} m real, {:+.3} m simulated with the preset's {:+.3} m, so the walk is simulated with {:+.3} m",
            o.case.display(),
            o.real_median_m,
            o.simulated_median_m,
            o.preset_m,
            o.offset_m
        )?;
    }
    writeln!(out, "{HANYANG_DATA}")?;
    writeln!(out)?;
    write!(out, "{}", c.markdown())?;
    Ok(())
}

/// The Kolakowski excess with cited wardrobes, and its sensitivity to the hand-set furniture materials.
fn kolakowski_sensitivity(
    data: &std::path::Path,
    seeds: u64,
    base: &[crate::validate::kolakowski::LabelFigures],
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    use crate::validate::kolakowski::{self as k, FLAT};
    let excess = |rows: &[k::LabelFigures], label: &str| {
        rows.iter()
            .find(|r| r.label == label)
            .map_or(f64::NAN, |r| r.simulated_excess_m * 100.0)
    };
    let measured = |label: &str| {
        base.iter()
            .find(|r| r.label == label)
            .map_or(f64::NAN, |r| r.measured_excess_m * 100.0)
    };
    writeln!(
        out,
        "The simulated excess against the furniture's materials: the wardrobes' chipboard (ITU-R P.2040) and each hand-set material's εr − 1 and loss halved and doubled"
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "| flat | NLOS excess | Δ vs measured {:+.1} cm | NDP NLOS excess | Δ vs measured {:+.1} cm |",
        measured("NLOS"),
        measured("NDP NLOS")
    )?;
    writeln!(out, "|---|---|---|---|---|")?;
    let mut variants = vec![("as shipped".to_string(), FLAT.to_string())];
    for material in ["chipboard", "bookcase", "mattress"] {
        for factor in [0.5, 2.0] {
            variants.push((
                format!("{material} × {factor}"),
                k::with_scaled_material(FLAT, material, factor)?,
            ));
        }
    }
    for (i, (name, text)) in variants.iter().enumerate() {
        let rows = if i == 0 {
            base.to_vec()
        } else {
            k::compare_flat(data, text, seeds)?
        };
        let (n, d) = (excess(&rows, "NLOS"), excess(&rows, "NDP NLOS"));
        writeln!(
            out,
            "| {name} | {n:+.1} cm | {:+.0} % | {d:+.1} cm | {:+.0} % |",
            100.0 * (n - measured("NLOS")) / measured("NLOS"),
            100.0 * (d - measured("NDP NLOS")) / measured("NDP NLOS")
        )?;
    }
    Ok(())
}
