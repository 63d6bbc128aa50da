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

/// Format a number for CSV with full round-trip precision.
pub fn num(x: f64) -> String {
    format!("{x:e}")
}

/// The `summary.json` of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Case name.
    pub case: String,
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
