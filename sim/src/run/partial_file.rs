//! A file written under `NAME.partial` and renamed to `NAME` only when complete, so an interrupted
//! run never leaves a file that looks whole.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An output file being written.
#[derive(Debug)]
pub struct PartialFile {
    out: BufWriter<File>,
    partial: PathBuf,
    target: PathBuf,
}

impl PartialFile {
    /// Starts writing `target` (as `target.partial` until [`PartialFile::finish`]).
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let mut partial = target.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let out = BufWriter::new(File::create(&partial)?);
        Ok(Self {
            out,
            partial,
            target: target.to_path_buf(),
        })
    }

    /// The writer.
    pub fn out(&mut self) -> &mut BufWriter<File> {
        &mut self.out
    }

    /// For an interrupted run: flushes what was written and leaves it under its `.partial` name.
    pub fn abandon(mut self) -> std::io::Result<PathBuf> {
        self.out.flush()?;
        Ok(self.partial)
    }

    /// Flushes and moves the file to its final name.
    pub fn finish(mut self) -> std::io::Result<PathBuf> {
        self.out.flush()?;
        self.out.get_ref().sync_all()?;
        std::fs::rename(&self.partial, &self.target)?;
        Ok(self.target)
    }
}
