//! Writing results: whole files or none (temporary name, then rename),
//! CSV tables and the run summary.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use sph_core::{Result, SphError};

/// Write `bytes` to `path` atomically: into `path.tmp` first, then renamed,
/// so a killed run never leaves half a file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| SphError::io(dir, e))?;
        }
    }
    let tmp = tmp_name(path);
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        SphError::io(path, e)
    })
}

/// The temporary name used by [`write_atomic`] for `path`.
pub fn tmp_name(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|s| s.to_os_string()).unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// A CSV table built in memory and written atomically.
#[derive(Debug, Clone)]
pub struct Csv {
    header: Vec<String>,
    comments: Vec<String>,
    body: String,
}

impl Csv {
    /// A table with these column names.
    pub fn new(columns: &[&str]) -> Self {
        Self {
            header: columns.iter().map(|s| s.to_string()).collect(),
            comments: Vec::new(),
            body: String::new(),
        }
    }

    /// A `# ...` line written above the header.
    pub fn comment(&mut self, text: &str) {
        self.comments.push(text.to_string());
    }

    /// Append a row of already formatted cells.
    pub fn row(&mut self, cells: &[String]) {
        debug_assert_eq!(cells.len(), self.header.len());
        self.body.push_str(&cells.join(","));
        self.body.push('\n');
    }

    /// The CSV text.
    pub fn render(&self) -> String {
        let mut s = String::new();
        for c in &self.comments {
            s.push_str("# ");
            s.push_str(c);
            s.push('\n');
        }
        s.push_str(&self.header.join(","));
        s.push('\n');
        s.push_str(&self.body);
        s
    }

    /// Write atomically to `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_atomic(path, self.render().as_bytes())
    }
}

/// A CSV table written as it grows: the header when it is created, then
/// one whole line per [`CsvLog::row`], handed to the system at once, so a
/// run killed at any moment leaves every row before the last output
/// complete and readable.
#[derive(Debug)]
pub struct CsvLog {
    path: PathBuf,
    file: std::fs::File,
    columns: usize,
}

impl CsvLog {
    /// Create (or truncate) `path` and write the header.
    pub fn create(path: &Path, columns: &[&str]) -> Result<Self> {
        let mut file = std::fs::File::create(path).map_err(|e| SphError::io(path, e))?;
        file.write_all(format!("{}\n", columns.join(",")).as_bytes()).map_err(|e| SphError::io(path, e))?;
        Ok(Self { path: path.to_path_buf(), file, columns: columns.len() })
    }

    /// Go on with the table at `path` of a run resumed after its first
    /// `keep` rows: the rows past them (written after the checkpoint) are
    /// cut, the file rewritten whole, and those rows returned as cells. A
    /// header other than `columns`, or fewer rows, is an error.
    pub fn resume(path: &Path, columns: &[&str], keep: usize) -> Result<(Self, Vec<Vec<String>>)> {
        let text = std::fs::read_to_string(path).map_err(|e| SphError::io(path, e))?;
        let mut lines = text.lines();
        let header = columns.join(",");
        if lines.next() != Some(header.as_str()) {
            return Err(SphError::io(path, "its header is not this run's: it cannot be resumed"));
        }
        let rows: Vec<Vec<String>> =
            lines.take(keep).map(|l| l.split(',').map(String::from).collect()).collect();
        if rows.len() < keep || rows.iter().any(|r| r.len() != columns.len()) {
            return Err(SphError::io(path, format!("holds fewer than the checkpoint's {keep} whole rows")));
        }
        let mut kept = format!("{header}\n");
        for r in &rows {
            kept.push_str(&r.join(","));
            kept.push('\n');
        }
        write_atomic(path, kept.as_bytes())?;
        let file = std::fs::OpenOptions::new().append(true).open(path).map_err(|e| SphError::io(path, e))?;
        Ok((Self { path: path.to_path_buf(), file, columns: columns.len() }, rows))
    }

    /// Append one row of formatted cells, in one write.
    pub fn row(&mut self, cells: &[String]) -> Result<()> {
        debug_assert_eq!(cells.len(), self.columns);
        let mut line = cells.join(",");
        line.push('\n');
        self.file.write_all(line.as_bytes()).map_err(|e| SphError::io(&self.path, e))?;
        self.file.flush().map_err(|e| SphError::io(&self.path, e))
    }
}

/// Format a number for CSV with full round-trip precision.
pub fn num(x: f64) -> String {
    format!("{x:e}")
}

/// Where a run stands, as `summary.json` says it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Still stepping: the summary is rewritten at each snapshot, and one
    /// left in this state after the process ended means it was killed.
    Running,
    /// Reached `t_end`.
    Finished,
    /// Stopped by an error (the guard, a failed solve); `error` says which.
    Stopped,
    /// Stopped by a signal after a completed step; `error` says which.
    Interrupted,
}

/// The `summary.json` of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Case name.
    pub case: String,
    /// Where the run stands.
    pub status: RunStatus,
    /// Named scalar results (errors, orders, counts).
    pub metrics: BTreeMap<String, f64>,
    /// Wall-clock time of the run in seconds.
    pub wall_time_s: f64,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
    /// The error that stopped the run, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl Summary {
    /// A summary with no metrics yet.
    pub fn new(case: &str) -> Self {
        Self {
            case: case.to_string(),
            status: RunStatus::Running,
            metrics: BTreeMap::new(),
            wall_time_s: 0.0,
            files: Vec::new(),
            error: None,
        }
    }

    /// Record a metric. Non-finite values are kept out of the JSON (which
    /// cannot hold them) and recorded as an error instead.
    pub fn metric(&mut self, name: &str, value: f64) -> Result<()> {
        if !value.is_finite() {
            return Err(SphError::invalid(name, value, "metric is not finite"));
        }
        self.metrics.insert(name.to_string(), value);
        Ok(())
    }

    /// Write `summary.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let json =
            serde_json::to_string_pretty(self).map_err(|e| SphError::io(dir.join("summary.json"), e))?;
        write_atomic(&dir.join("summary.json"), json.as_bytes())
    }
}

/// The file in an output folder that lists what the run (or
/// `swallowing-frames`) wrote there.
pub const MANIFEST: &str = "manifest.json";

/// Size and modification time of a file, to tell whether it was changed
/// after its writer recorded it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Stamp {
    /// Size in bytes.
    pub bytes: u64,
    /// Modification time, nanoseconds since the Unix epoch.
    pub modified_ns: u128,
}

impl Stamp {
    /// The stamp of the file at `path` (None if it cannot be read).
    pub fn of(path: &Path) -> Option<Self> {
        let m = std::fs::metadata(path).ok()?;
        let modified_ns = m.modified().ok()?.duration_since(std::time::UNIX_EPOCH).ok()?.as_nanos();
        Some(Self { bytes: m.len(), modified_ns })
    }
}

/// One file of a [`Manifest`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct ManifestEntry {
    /// Path relative to the folder.
    pub name: String,
    /// Its stamp when the writer finished (None while a run is in progress,
    /// since its files still grow).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stamp: Option<Stamp>,
}

/// What one writer put into an output folder (`manifest.json`).
///
/// The rule for a folder that holds another run's outputs: the new run
/// first removes the files the old manifest lists, so that no stale
/// snapshot or table of the earlier run is left to be mistaken for this
/// one's. It refuses instead, naming the folder and `--overwrite`, when one
/// of those files was changed after its writer finished (a hand-edited
/// keyframe), or when the folder holds outputs with no manifest (written
/// by an earlier version); with `--overwrite` it removes the listed files
/// anyway, or writes over the unlisted ones. A folder written by the other
/// command (`sph run` into a `swallowing-frames` folder) is always
/// refused: a run may read its inputs from there.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Manifest {
    /// The command that wrote the folder (`sph run`, `sph swallowing-frames`).
    pub written_by: String,
    /// The files, relative to the folder.
    pub files: Vec<ManifestEntry>,
}

impl Manifest {
    /// A manifest of `files` written by `writer`; `stamped` records each
    /// file's current stamp (for a writer that has finished).
    pub fn new(writer: &str, dir: &Path, files: &[String], stamped: bool) -> Self {
        let mut seen = std::collections::BTreeSet::new();
        let files = files
            .iter()
            .filter(|f| f.as_str() != MANIFEST && seen.insert(f.as_str()))
            .map(|f| ManifestEntry {
                name: f.clone(),
                stamp: if stamped { Stamp::of(&dir.join(f)) } else { None },
            })
            .collect();
        Self { written_by: writer.to_string(), files }
    }

    /// Write it atomically into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(MANIFEST);
        let json = serde_json::to_string_pretty(self).map_err(|e| SphError::io(&path, e))?;
        write_atomic(&path, json.as_bytes())
    }

    /// Read `dir`'s manifest, if it has one.
    pub fn read(dir: &Path) -> Result<Option<Self>> {
        let path = dir.join(MANIFEST);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| {
                SphError::invalid(
                    path.display().to_string(),
                    "(its contents)",
                    format!("is not a manifest this version reads ({e}); pass --overwrite to ignore it"),
                )
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(SphError::io(&path, e)),
        }
    }
}

/// Make `dir` ready for a new output of `writer` by the rule of
/// [`Manifest`]: create it, or remove the files an earlier manifest of the
/// same writer lists. `legacy` names a file whose presence without a
/// manifest marks outputs of an earlier version (`summary.json`).
pub fn claim_folder(dir: &Path, writer: &str, legacy: &str, overwrite: bool) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| SphError::io(dir, e))?;
    let refuse = |why: String| {
        SphError::invalid(
            "output folder",
            dir.display(),
            format!("{why}; pass --overwrite to replace them, or choose another folder"),
        )
    };
    let manifest = match Manifest::read(dir) {
        Ok(m) => m,
        Err(_) if overwrite => None,
        Err(e) => return Err(e),
    };
    let Some(manifest) = manifest else {
        if dir.join(legacy).exists() && !overwrite {
            return Err(refuse(format!(
                "it holds outputs ({legacy}) with no {MANIFEST} (written by an earlier version)"
            )));
        }
        return Ok(());
    };
    if manifest.written_by != writer {
        return Err(SphError::invalid(
            "output folder",
            dir.display(),
            format!(
                "it holds the files of `{}`, which a `{writer}` may read; choose another folder",
                manifest.written_by
            ),
        ));
    }
    for entry in &manifest.files {
        let name = Path::new(&entry.name);
        // only plain relative names inside the folder are removed
        if name.is_absolute() || name.components().any(|c| !matches!(c, std::path::Component::Normal(_))) {
            return Err(SphError::invalid(
                dir.join(MANIFEST).display().to_string(),
                &entry.name,
                "lists a file outside its folder",
            ));
        }
        let path = dir.join(name);
        if let (Some(then), false) = (entry.stamp, overwrite) {
            if Stamp::of(&path).is_some_and(|now| now != then) {
                return Err(refuse(format!("its {} was changed after `{writer}` wrote it", entry.name)));
            }
        }
    }
    for entry in &manifest.files {
        for path in [dir.join(&entry.name), tmp_name(&dir.join(&entry.name))] {
            match std::fs::remove_file(&path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(SphError::io(&path, e)),
            }
        }
    }
    let path = dir.join(MANIFEST);
    std::fs::remove_file(&path).map_err(|e| SphError::io(&path, e))
}
