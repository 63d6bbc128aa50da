//! A small VTK XML writer: one `.vtu` (UnstructuredGrid of vertices) per
//! snapshot and a `.pvd` collection indexing them by time, so ParaView plays
//! the run. ASCII encoding, so the files are readable and diffable.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use sph_core::{Particles, Result};

use crate::output::write_atomic;

/// Render particles as a VTU document: points (z = 0 in 2D, y = z = 0 in
/// 1D), one vertex cell per particle, point data `velocity` (3 components),
/// `pressure`, `density`, `kind` (0 fluid, 1 wall, 2 ghost).
pub fn vtu_string<const D: usize>(p: &Particles<D>) -> String {
    let n = p.len();
    let mut s = String::with_capacity(200 + n * 120);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
    s.push_str("  <UnstructuredGrid>\n");
    let _ = writeln!(s, "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    s.push_str("      <PointData Scalars=\"pressure\" Vectors=\"velocity\">\n");
    let vec3 = |s: &mut String, name: &str, v: &[sph_core::Vector<D>]| {
        let _ = writeln!(
            s,
            "        <DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
        );
        for x in v {
            for k in 0..3 {
                let c = if k < D { x[k] } else { 0.0 };
                let _ = write!(s, "{c:e} ");
            }
            s.push('\n');
        }
        s.push_str("        </DataArray>\n");
    };
    vec3(&mut s, "velocity", &p.vel);
    let scalar = |s: &mut String, name: &str, v: &[f64]| {
        let _ = writeln!(s, "        <DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">");
        for x in v {
            let _ = writeln!(s, "{x:e}");
        }
        s.push_str("        </DataArray>\n");
    };
    scalar(&mut s, "pressure", &p.p);
    scalar(&mut s, "density", &p.rho);
    s.push_str("        <DataArray type=\"Int32\" Name=\"kind\" format=\"ascii\">\n");
    for k in &p.kind {
        let _ = writeln!(s, "{}", k.code());
    }
    s.push_str("        </DataArray>\n      </PointData>\n      <Points>\n");
    vec3(&mut s, "Points", &p.pos);
    s.push_str("      </Points>\n      <Cells>\n");
    s.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = writeln!(s, "{i}");
    }
    s.push_str(
        "        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n",
    );
    for i in 0..n {
        let _ = writeln!(s, "{}", i + 1);
    }
    s.push_str("        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..n {
        s.push_str("1\n");
    }
    s.push_str("        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// Writes numbered snapshots and keeps the `.pvd` index current.
#[derive(Debug, Clone)]
pub struct VtkSeries {
    dir: PathBuf,
    prefix: String,
    entries: Vec<(f64, String)>,
}

impl VtkSeries {
    /// Snapshots `DIR/PREFIX_NNNNN.vtu`, index `DIR/PREFIX.pvd`.
    pub fn new(dir: &Path, prefix: &str) -> Self {
        Self { dir: dir.to_path_buf(), prefix: prefix.to_string(), entries: Vec::new() }
    }

    /// Write one snapshot at time `t` and rewrite the index.
    pub fn write<const D: usize>(&mut self, t: f64, p: &Particles<D>) -> Result<String> {
        let name = format!("{}_{:05}.vtu", self.prefix, self.entries.len());
        write_atomic(&self.dir.join(&name), vtu_string(p).as_bytes())?;
        self.entries.push((t, name.clone()));
        write_atomic(&self.pvd_path(), self.pvd_string().as_bytes())?;
        Ok(name)
    }

    /// The snapshots written so far: time and file name.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Go on from snapshots written before (a resumed run): the next one
    /// is numbered after them, and the index lists them all.
    pub fn restore(&mut self, entries: Vec<(f64, String)>) {
        self.entries = entries;
    }

    /// Path of the `.pvd` index.
    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.prefix))
    }

    /// Number of snapshots written.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True before the first snapshot.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    fn pvd_string(&self) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, f) in &self.entries {
            let _ = writeln!(s, "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>");
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::{ParticleKind, Vector};

    /// Read back a DataArray by name: the numbers between its tags.
    fn array(doc: &str, name: &str) -> Vec<f64> {
        let tag = format!("Name=\"{name}\"");
        let start = doc.find(&tag).expect("array present");
        let body_start = start + doc[start..].find('>').unwrap() + 1;
        let body_end = body_start + doc[body_start..].find("</DataArray>").unwrap();
        doc[body_start..body_end].split_whitespace().map(|t| t.parse().unwrap()).collect()
    }

    #[test]
    fn vtu_round_trips_points_and_fields() {
        let mut p = Particles::<2>::new();
        p.push(Vector::<2>::new(0.5, -1.25), Vector::<2>::new(1.0, 2.0), 1.0, 1000.0, ParticleKind::Fluid);
        p.push(Vector::<2>::new(3.0, 4.0), Vector::<2>::zeros(), 1.0, 1002.5, ParticleKind::Wall);
        p.p[0] = 123.456;
        let doc = vtu_string(&p);
        assert!(doc.contains("NumberOfPoints=\"2\" NumberOfCells=\"2\""));
        assert_eq!(array(&doc, "Points"), vec![0.5, -1.25, 0.0, 3.0, 4.0, 0.0]);
        assert_eq!(array(&doc, "velocity"), vec![1.0, 2.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(array(&doc, "pressure"), vec![123.456, 0.0]);
        assert_eq!(array(&doc, "density"), vec![1000.0, 1002.5]);
        assert_eq!(array(&doc, "kind"), vec![0.0, 1.0]);
        assert_eq!(array(&doc, "offsets"), vec![1.0, 2.0]);
        assert_eq!(array(&doc, "types"), vec![1.0, 1.0]);
        // well-formed: every opened element is closed
        for tag in ["VTKFile", "UnstructuredGrid", "Piece", "PointData", "Points", "Cells"] {
            assert_eq!(
                doc.matches(&format!("<{tag}")).count(),
                doc.matches(&format!("</{tag}>")).count(),
                "{tag}"
            );
        }
        assert_eq!(doc.matches("<DataArray").count(), doc.matches("</DataArray>").count());
    }

    #[test]
    fn series_writes_an_index_of_its_snapshots() {
        let dir = std::env::temp_dir().join(format!("sph-vtk-test-{}", std::process::id()));
        let mut s = VtkSeries::new(&dir, "snap");
        let mut p = Particles::<3>::new();
        p.push(Vector::<3>::new(1.0, 2.0, 3.0), Vector::<3>::zeros(), 1.0, 1.0, ParticleKind::Fluid);
        s.write(0.0, &p).unwrap();
        s.write(0.5, &p).unwrap();
        let pvd = std::fs::read_to_string(s.pvd_path()).unwrap();
        assert!(pvd.contains("file=\"snap_00000.vtu\"") && pvd.contains("file=\"snap_00001.vtu\""));
        assert!(pvd.contains("timestep=\"5e-1\""));
        assert!(dir.join("snap_00001.vtu").exists());
        assert!(!dir.join("snap_00001.vtu.tmp").exists(), "no temporary left behind");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
