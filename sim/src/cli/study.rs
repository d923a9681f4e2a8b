//! `uwbsim study` and `uwbsim merge`: NLOS robustness studies.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use crate::study::execute::ExecuteError;
use crate::study::{Manifest, Progress, Shard, Study, execute, finish};

/// Options of `uwbsim study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Study file (TOML, e.g. `worlds/studies/body_shadowing.toml`).
    pub file: PathBuf,
    /// Parallel runs (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output folder (default: `studies/<study name>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only slice K of N (`--shard 2/8`); combine the slices with `uwbsim merge`.
    #[arg(long)]
    pub shard: Option<String>,
    /// Continue an interrupted study in `--out`, running only the missing runs.
    #[arg(long)]
    pub resume: bool,
}

/// Options of `uwbsim merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' output folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where to write the merged outputs (default: the first folder's parent / `<study name>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Progress on stderr: a line redrawn in place on a terminal, plain lines every ~10 % otherwise.
struct Reporter {
    name: String,
    start: Instant,
    first_done: Option<usize>,
    terminal: bool,
    last_tenth: usize,
}

impl Reporter {
    fn show(&mut self, p: Progress) {
        let base = *self.first_done.get_or_insert(p.done);
        let elapsed = self.start.elapsed().as_secs_f64();
        let rate = (p.done - base) as f64 / elapsed.max(1e-9);
        let left = p.total - p.done;
        let eta = if rate > 0.0 {
            format!("{:.0} s", left as f64 / rate)
        } else {
            "–".into()
        };
        let line = format!(
            "{}: {}/{} runs, {:.1} runs/s, ETA {eta}",
            self.name, p.done, p.total, rate
        );
        let mut err = std::io::stderr();
        if self.terminal {
            let _ = write!(err, "\r{line}\x1b[K");
            if p.done == p.total {
                let _ = writeln!(err);
            }
        } else {
            let tenth = (p.done * 10).checked_div(p.total).unwrap_or(10);
            if tenth > self.last_tenth || p.done == p.total {
                self.last_tenth = tenth;
                let _ = writeln!(err, "{line}");
            }
        }
    }
}

pub(super) fn run(args: &StudyArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let study = Study::load(&args.file)?;
    let shard = match &args.shard {
        Some(s) => Shard::parse(s).map_err(|e| anyhow::anyhow!("--shard: {e}"))?,
        None => Shard::ALL,
    };
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    if jobs == 0 {
        anyhow::bail!("--jobs must be ≥ 1");
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("studies").join(&study.name));
    let cancel = crate::interrupt::watch();
    let mut reporter = Reporter {
        name: study.name.clone(),
        start: Instant::now(),
        first_done: None,
        terminal: std::io::stderr().is_terminal(),
        last_tenth: 0,
    };
    let started = Instant::now();
    let progress = execute(&study, &dir, jobs, shard, args.resume, &cancel, &mut |p| {
        reporter.show(p)
    })
    .map_err(|e| match e {
        // The library's errors name no flags; here they can.
        ExecuteError::AlreadyHoldsStudy { path } => anyhow::anyhow!(
            "{}: already holds a study: add --resume to continue it, or choose another --out",
            path.display()
        ),
        ExecuteError::DifferentStudy { path } => anyhow::anyhow!(
            "{}: holds a different study (or another shard, or another uwbsim version): --resume continues only the same one",
            path.display()
        ),
        e => e.into(),
    })?;
    let seconds = started.elapsed().as_secs_f64();
    if progress.done < progress.total {
        anyhow::bail!(
            "interrupted: {} of {} runs done, kept in {}; continue with `uwbsim study {} --out {} --resume{}`",
            progress.done,
            progress.total,
            dir.join(crate::study::execute::RUNS).display(),
            args.file.display(),
            dir.display(),
            args.shard
                .as_ref()
                .map_or(String::new(), |s| format!(" --shard {s}"))
        );
    }
    writeln!(
        out,
        "uwbsim study: {} ({}): {} runs in {seconds:.2} s ({:.1} runs/s, {jobs} job{})",
        study.name,
        args.file.display(),
        progress.ran,
        progress.ran as f64 / seconds.max(1e-9),
        if jobs == 1 { "" } else { "s" }
    )?;
    if shard != Shard::ALL {
        writeln!(
            out,
            "shard {}/{} done in {}; combine all shards with `uwbsim merge DIR…`",
            shard.k,
            shard.n,
            dir.display()
        )?;
        return Ok(());
    }
    let files = finish(&study, &[dir.join(crate::study::execute::RUNS)], &dir)?;
    for f in files {
        writeln!(out, "wrote {}", f.display())?;
    }
    Ok(())
}

/// The folders must be the slices of one split, each once, all there and each complete.
fn check_shards(manifests: &[(PathBuf, Manifest)]) -> anyhow::Result<()> {
    let Some((first, m0)) = manifests.first() else {
        return Ok(());
    };
    let n = m0.shard.n;
    let mut holder: Vec<Option<&PathBuf>> = vec![None; n];
    for (dir, m) in manifests {
        if m.shard.n != n {
            anyhow::bail!(
                "merge: {} holds shard {}/{} but {} holds shard {}/{}: slices of different splits",
                first.display(),
                m0.shard.k,
                n,
                dir.display(),
                m.shard.k,
                m.shard.n
            );
        }
        if let Some(other) = holder[m.shard.k - 1].replace(dir) {
            anyhow::bail!(
                "merge: {} and {} both hold shard {}/{n}",
                other.display(),
                dir.display(),
                m.shard.k
            );
        }
    }
    let absent: Vec<String> = (1..=n)
        .filter(|k| holder[k - 1].is_none())
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !absent.is_empty() {
        let one = absent.len() == 1;
        anyhow::bail!(
            "merge: shard{} {} {} missing; nothing written",
            if one { "" } else { "s" },
            absent.join(", "),
            if one { "is" } else { "are" }
        );
    }
    for (dir, m) in manifests {
        let expected = (0..m.runs).filter(|r| m.shard.holds(*r)).count();
        let have = crate::study::execute::index_runs(&[dir.join(crate::study::execute::RUNS)])?
            .iter()
            .filter(|e| m.shard.holds(e.0))
            .count();
        if have < expected {
            anyhow::bail!(
                "merge: {} (shard {}/{}) holds {have} of its {expected} runs: still running, or stopped (continue it with `uwbsim study … --shard {}/{} --out {} --resume`); nothing written",
                dir.display(),
                m.shard.k,
                m.shard.n,
                m.shard.k,
                m.shard.n,
                dir.display()
            );
        }
    }
    Ok(())
}

pub(super) fn merge(args: &MergeArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut manifests: Vec<(PathBuf, Manifest)> = Vec::new();
    for d in &args.dirs {
        let path = d.join(crate::study::execute::MANIFEST);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("{}: not a study folder", d.display()))?;
        let m: Manifest = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a study manifest", path.display()))?;
        if let Some((first, m0)) = manifests.first()
            && !m0.same_study(&m)
        {
            anyhow::bail!(
                "{} and {} hold different studies (or uwbsim versions)",
                first.display(),
                d.display()
            );
        }
        manifests.push((d.clone(), m));
    }
    let Some((first_dir, manifest)) = manifests.first().cloned() else {
        anyhow::bail!("merge: give at least one folder");
    };
    check_shards(&manifests)?;
    let study = Study::from_manifest(&manifest.study_text, &manifest.world_texts, &manifest.study)?;
    let sources: Vec<PathBuf> = manifests
        .iter()
        .map(|(d, _)| d.join(crate::study::execute::RUNS))
        .collect();
    let index = crate::study::execute::index_runs(&sources)?;
    let missing = study.runs().saturating_sub(index.len());
    if missing > 0 {
        anyhow::bail!(
            "merge: {missing} of {} runs are missing (not every shard finished?); nothing written",
            study.runs()
        );
    }
    let dir = args.out.clone().unwrap_or_else(|| {
        first_dir.parent().map_or_else(
            || PathBuf::from(&manifest.study),
            |p| p.join(&manifest.study),
        )
    });
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    // The merged records, in run order, as one folder of the whole study.
    let merged = dir.join(crate::study::execute::RUNS);
    let partial = crate::record::partial_path(&merged);
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(&partial)
            .with_context(|| format!("{}: cannot create", partial.display()))?,
    );
    crate::study::execute::for_each_indexed(&index, &sources, |r| {
        let line = serde_json::to_string(r).map_err(std::io::Error::other)?;
        writeln!(w, "{line}")
    })?;
    w.flush()?;
    drop(w);
    std::fs::rename(&partial, &merged)?;
    let whole = Manifest {
        shard: Shard::ALL,
        ..manifest.clone()
    };
    crate::output::write_json_atomically(&dir.join(crate::study::execute::MANIFEST), &whole)?;
    // Run 0's trajectory (for the report's plot) from the shard that ran it.
    if let Some(t) = manifests
        .iter()
        .map(|(d, _)| d.join(crate::study::execute::TRAJECTORY))
        .find(|p| p.exists())
    {
        let target = dir.join(crate::study::execute::TRAJECTORY);
        if t != target {
            std::fs::copy(&t, &target)
                .with_context(|| format!("{}: cannot copy to {}", t.display(), target.display()))?;
        }
    }
    let files = finish(&study, &[merged], &dir)?;
    writeln!(
        out,
        "uwbsim merge: {} folders, {} runs",
        manifests.len(),
        study.runs()
    )?;
    for f in files {
        writeln!(out, "wrote {}", f.display())?;
    }
    Ok(())
}
