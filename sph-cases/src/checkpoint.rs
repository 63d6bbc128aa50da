//! Checkpoints: the full state of a run at an output time, from which
//! `sph run SCENE --out DIR --resume` goes on.
//!
//! `DIR/checkpoint.bin` holds a magic line, the length of a JSON header,
//! the header (format and program version, the scene as JSON, counts, the
//! times as the bits of their `f64`, what the runner and the case's
//! observer carry, a digest of each file the scene's build read, the
//! particles taken out so far) and then the particle state (fluid
//! positions and velocities, fluid and wall densities) as little-endian
//! `f64`, so that
//! every number comes back bit for bit. It is written to a temporary name
//! and renamed. After the state come what the run carries into its next
//! step ([`sph_core::Continuation`]): the integrator's stored rate, if any
//! (its positions, velocities and densities), and the positions every
//! particle had at the last neighbour search, from which a resumed run
//! builds the same neighbour lists, and the drift's stored shift. So
//! writing a checkpoint changes nothing in the run, and a resumed run
//! computes the same numbers in the same order as the run left alone.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use sph_core::{Continuation, Result, SphError, SphState, Vector};

use crate::output::write_atomic;

/// The file name in the output folder.
pub const CHECKPOINT: &str = "checkpoint.bin";

const MAGIC: &str = "SPH-CHECKPOINT";
/// Bumped when the layout changes; a checkpoint of another format is refused.
pub const FORMAT: u32 = 7;

/// What the runner carries across a checkpoint besides the particles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Layout version.
    pub format: u32,
    /// The program's version (`CARGO_PKG_VERSION`).
    pub version: String,
    /// The scene, as `Scene::to_json` writes it.
    pub scene: String,
    /// Dimension.
    pub dim: usize,
    /// Fluid particles.
    pub n_fluid: usize,
    /// Densities (fluid, then walls).
    pub n_rho: usize,
    /// Simulated time, as `f64::to_bits`.
    pub time_bits: u64,
    /// Steps taken.
    pub step: u64,
    /// The time step, as bits.
    pub dt_bits: u64,
    /// Diagnostics rows written up to this state (the header not counted).
    pub rows: usize,
    /// The next snapshot time, as bits.
    pub next_snapshot_bits: u64,
    /// The next checkpoint time, as bits.
    pub next_checkpoint_bits: u64,
    /// CSV snapshots written.
    pub n_csv: usize,
    /// VTK snapshots written: time bits and file name.
    pub vtk: Vec<(u64, String)>,
    /// Files written, relative to the folder.
    pub files: Vec<String>,
    /// The case's observer's own state ([`crate::runner::Observer::save`]).
    pub observer: Value,
    /// What the pressure model carries between steps
    /// (`EquationOfState::carried`), as bits.
    pub eos: Vec<u64>,
    /// The files the build read besides the scene (`Setup::inputs`), each
    /// with the digest of its contents ([`digests`]).
    pub inputs: Vec<(String, u64)>,
    /// The particles taken out of the run so far ([`removed_record`]).
    pub removed: Vec<RemovedRecord>,
    /// The shape of the continuation whose numbers follow the state in
    /// the file ([`ContinuationShape::of`]).
    pub continuation: ContinuationShape,
}

/// What the header records of the [`Continuation`] written with it: the
/// counts by which its numbers are read back, and the boundary's sources.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ContinuationShape {
    /// The time of the integrator's stored rate, as bits (`None`: it
    /// stores none); the rate follows the state in the file.
    pub rate_time_bits: Option<u64>,
    /// The densities of the stored rate (fluid, then walls).
    pub rate_rho: usize,
    /// Particles (fluid, walls, ghosts) of the neighbour lists' reference,
    /// whose positions come last in the file (0: no valid list).
    pub neighbour_rows: usize,
    /// The boundary's sources at that search.
    pub neighbour_source: Vec<u32>,
    /// Fluid particles of the drift's stored shift, whose vectors follow
    /// the neighbour positions (0: none).
    pub shift_rows: usize,
    /// The time step of the last step taken, as bits.
    pub step_dt_bits: u64,
}

impl ContinuationShape {
    /// The record of `c`.
    pub fn of<const D: usize>(c: &Continuation<D>) -> Self {
        Self {
            rate_time_bits: c.rate.as_ref().map(|(t, _)| t.to_bits()),
            rate_rho: c.rate.as_ref().map_or(0, |(_, r)| r.rho.len()),
            neighbour_rows: c.neighbour_pos.len(),
            neighbour_source: c.neighbour_source.clone(),
            shift_rows: c.shift.len(),
            step_dt_bits: c.step_dt.to_bits(),
        }
    }
}

/// A particle taken out of the run ([`sph_core::Removed`]), its numbers
/// as bits: time, step, id, position, velocity, mass.
pub type RemovedRecord = (u64, u64, usize, Vec<u64>, Vec<u64>, u64);

/// The header's record of the particles taken out.
pub fn removed_record<const D: usize>(removed: &[sph_core::Removed<D>]) -> Vec<RemovedRecord> {
    let bits = |v: &Vector<D>| v.iter().map(|x| x.to_bits()).collect();
    removed
        .iter()
        .map(|r| (r.time.to_bits(), r.step, r.id, bits(&r.pos), bits(&r.vel), r.mass.to_bits()))
        .collect()
}

/// The particles taken out, from the header; a record of another
/// dimension is an error.
pub fn removed_from<const D: usize>(h: &Header) -> Result<Vec<sph_core::Removed<D>>> {
    let vector = |b: &[u64]| -> Result<Vector<D>> {
        if b.len() != D {
            return Err(SphError::invalid(
                "--resume",
                "checkpoint.bin",
                "holds a removed particle of another dimension",
            ));
        }
        Ok(Vector::<D>::from_fn(|k, _| f64::from_bits(b[k])))
    };
    h.removed
        .iter()
        .map(|(t, step, id, x, v, m)| {
            Ok(sph_core::Removed {
                time: f64::from_bits(*t),
                step: *step,
                id: *id,
                pos: vector(x)?,
                vel: vector(v)?,
                mass: f64::from_bits(*m),
            })
        })
        .collect()
}

/// Each file's path (as written) and the 64-bit FNV-1a digest of its
/// bytes (Fowler, Noll & Vo; offset basis 0xcbf29ce484222325, prime
/// 0x100000001b3): enough to tell that a keyframe file was edited between
/// a run and its resume, not a cryptographic hash.
pub fn digests(paths: &[std::path::PathBuf]) -> Result<Vec<(String, u64)>> {
    paths
        .iter()
        .map(|p| {
            let bytes = std::fs::read(p).map_err(|e| SphError::io(p, e))?;
            let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
                (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
            });
            Ok((p.display().to_string(), h))
        })
        .collect()
}

/// Refuse a resume whose input files (`now`, from [`digests`]) are not
/// those of the checkpoint's run: the first one that differs is named.
pub fn same_inputs(dir: &Path, header: &Header, now: &[(String, u64)]) -> Result<()> {
    let path = dir.join(CHECKPOINT);
    let refuse = |why: String| SphError::invalid("--resume", path.display(), why);
    if header.inputs.len() != now.len() {
        return Err(refuse(format!(
            "was written by a run that read {} input files; this scene reads {}: rerun from the start",
            header.inputs.len(),
            now.len()
        )));
    }
    match header.inputs.iter().zip(now).find(|(a, b)| a.1 != b.1) {
        Some((_, (file, _))) => Err(refuse(format!(
            "was written when {file} had other contents: restore that file, or rerun from the start"
        ))),
        None => Ok(()),
    }
}

/// Write `header`, `state` and the continuation `c` to
/// `dir/checkpoint.bin`; an error if `header.continuation` is not the
/// record of `c` ([`ContinuationShape::of`]), by which it is read back.
pub fn write<const D: usize>(
    dir: &Path,
    header: &Header,
    state: &SphState<D>,
    c: &Continuation<D>,
) -> Result<()> {
    let path = dir.join(CHECKPOINT);
    if header.continuation != ContinuationShape::of(c) {
        return Err(SphError::invalid(
            "checkpoint",
            path.display(),
            "the header's record of the continuation is not that of the continuation written with it",
        ));
    }
    let json = serde_json::to_string(header).map_err(|e| SphError::io(&path, e))?;
    let mut bytes = format!("{MAGIC}\n{}\n{json}", json.len()).into_bytes();
    bytes.reserve(
        8 * (4 * D * state.pos.len() + 2 * state.rho.len() + D * (c.neighbour_pos.len() + c.shift.len())),
    );
    let mut put = |s: &SphState<D>| {
        for v in s.pos.iter().chain(&s.vel) {
            for k in 0..D {
                bytes.extend_from_slice(&v[k].to_le_bytes());
            }
        }
        for r in &s.rho {
            bytes.extend_from_slice(&r.to_le_bytes());
        }
    };
    put(state);
    if let Some((_, rate)) = &c.rate {
        if rate.pos.len() != state.pos.len() || rate.vel.len() != state.vel.len() {
            return Err(SphError::invalid(
                "checkpoint",
                path.display(),
                "the integrator's stored rate has another particle count than the state",
            ));
        }
        put(rate);
    }
    for v in c.neighbour_pos.iter().chain(&c.shift) {
        for k in 0..D {
            bytes.extend_from_slice(&v[k].to_le_bytes());
        }
    }
    write_atomic(&path, &bytes)
}

/// Read `dir/checkpoint.bin` for a run of `scene_json` in `D` dimensions:
/// its header, state and continuation. A missing file, another scene,
/// version, format or dimension is an error saying which.
pub fn read<const D: usize>(dir: &Path, scene_json: &str) -> Result<(Header, SphState<D>, Continuation<D>)> {
    let path = dir.join(CHECKPOINT);
    let refuse = |why: String| SphError::invalid("--resume", path.display(), why);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(refuse("there is no checkpoint to resume from (run without --resume)".into()))
        }
        Err(e) => return Err(SphError::io(&path, e)),
    };
    let bad = || refuse("is not a checkpoint this version reads (cut or corrupt)".into());
    let mut lines = bytes.splitn(3, |&b| b == b'\n');
    if lines.next() != Some(MAGIC.as_bytes()) {
        return Err(bad());
    }
    let len: usize = std::str::from_utf8(lines.next().ok_or_else(bad)?)
        .ok()
        .and_then(|s| s.parse().ok())
        .ok_or_else(bad)?;
    let rest = lines.next().ok_or_else(bad)?;
    if rest.len() < len {
        return Err(bad());
    }
    let header: Header = serde_json::from_slice(&rest[..len]).map_err(|_| bad())?;
    if header.format != FORMAT || header.version != env!("CARGO_PKG_VERSION") {
        return Err(refuse(format!(
            "was written by version {} (checkpoint format {}); this is {} (format {FORMAT}): rerun from the start",
            header.version,
            header.format,
            env!("CARGO_PKG_VERSION")
        )));
    }
    if header.scene != scene_json {
        return Err(refuse(format!(
            "was written for another scene{}: resume with the scene file and --set edits of that run",
            first_difference(&header.scene, scene_json)
        )));
    }
    if header.dim != D {
        return Err(bad());
    }
    let data = &rest[len..];
    let (n, m) = (header.n_fluid, header.n_rho);
    let rate_words = if header.continuation.rate_time_bits.is_some() {
        2 * D * n + header.continuation.rate_rho
    } else {
        0
    };
    if data.len()
        != 8 * (2 * D * n
            + m
            + rate_words
            + D * (header.continuation.neighbour_rows + header.continuation.shift_rows))
    {
        return Err(bad());
    }
    let mut words = data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")));
    let st = take_state(&mut words, n, m);
    let rate = header
        .continuation
        .rate_time_bits
        .map(|t| (f64::from_bits(t), take_state(&mut words, n, header.continuation.rate_rho)));
    let neighbour_pos = take_vectors(&mut words, header.continuation.neighbour_rows);
    let shift = take_vectors(&mut words, header.continuation.shift_rows);
    let c = Continuation {
        rate,
        neighbour_pos,
        neighbour_source: header.continuation.neighbour_source.clone(),
        shift,
        step_dt: f64::from_bits(header.continuation.step_dt_bits),
    };
    Ok((header, st, c))
}

/// The next `count` vectors of `words` (the length was checked).
fn take_vectors<const D: usize>(words: &mut impl Iterator<Item = f64>, count: usize) -> Vec<Vector<D>> {
    (0..count).map(|_| Vector::<D>::from_fn(|_, _| words.next().expect("length checked"))).collect()
}

/// The next state of `words`: `n` positions and velocities, `m` densities.
fn take_state<const D: usize>(words: &mut impl Iterator<Item = f64>, n: usize, m: usize) -> SphState<D> {
    let pos = take_vectors(words, n);
    let vel = take_vectors(words, n);
    let rho = words.by_ref().take(m).collect();
    SphState { pos, vel, rho }
}

/// Where two scenes' JSON first differ, for the message: the line of the
/// checkpoint's scene there.
fn first_difference(a: &str, b: &str) -> String {
    match a.lines().zip(b.lines()).find(|(x, y)| x != y) {
        Some((x, _)) => format!(" (it has `{}`)", x.trim()),
        None => String::new(),
    }
}
