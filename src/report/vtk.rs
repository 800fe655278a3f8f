//! A run as a time series for ParaView and OVITO: per frame one VTK XML
//! UnstructuredGrid file of the polygons (`disc_NNNNNN.vtu`: cells with their fragment,
//! velocity and angular velocity) and one of the beams (`beams_NNNNNN.vtu`: a line
//! between the two centres of mass of every beam, intact or broken, with its break
//! time); the plate once (`plate.vtu`); a collection `run.pvd` that lists the three
//! parts with the time of every frame (what ParaView opens); and `run.xyz`, the
//! polygon centres of every frame in extended XYZ (what OVITO opens as a trajectory).
//!
//! The field names carry their CGS unit (`velocity_cm_s`, `break_time_s`); coordinates
//! are in cm, every polygon 1 cm thick. Numbers are written in shortest round-trip
//! form, so a value read back is the simulated `f64` bit for bit. The frames come
//! from [`crate::sim::simulate_frames`]: writing them changes no simulated bit.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::error::{write_file, ReportError, Result};
use crate::sim::{label_fragments, Break, Disc, Snapshot};

/// VTK cell types.
const VTK_LINE: u8 = 3;
const VTK_POLYGON: u8 = 7;
const VTK_QUAD: u8 = 9;

/// The collection file, inside the output folder.
pub const PVD_FILE: &str = "run.pvd";
/// The extended-XYZ trajectory, inside the output folder.
pub const XYZ_FILE: &str = "run.xyz";
/// The plate, inside the output folder.
pub const PLATE_FILE: &str = "plate.vtu";

/// What [`FrameWriter::finish`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct FramesSummary {
    /// The collection file (open it in ParaView).
    pub pvd: PathBuf,
    /// Frames written.
    pub frames: usize,
    /// Files written.
    pub files: usize,
    /// Bytes written, all files together.
    pub bytes: u64,
}

/// Writes the frames of one run into a folder as they come.
pub struct FrameWriter {
    dir: PathBuf,
    disc: Disc,
    masses: Vec<f64>,
    /// Time and file names of every frame written.
    frames: Vec<(f64, String, String)>,
    xyz: std::io::BufWriter<std::fs::File>,
    /// Smallest and largest x reached by a polygon, cm (for the plate's extent).
    x_range: (f64, f64),
    bytes: u64,
    broken: Vec<bool>,
    break_time: Vec<f64>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Whether `name` is one of the per-frame files this module writes.
fn is_frame_file(name: &str) -> bool {
    let stem = name
        .strip_suffix(".vtu")
        .and_then(|s| s.strip_prefix("disc_").or_else(|| s.strip_prefix("beams_")));
    stem.is_some_and(|d| d.len() == 6 && d.bytes().all(|b| b.is_ascii_digit()))
}

impl FrameWriter {
    /// Creates `dir` if needed, removes the frame files of an earlier run there (only
    /// `disc_NNNNNN.vtu` and `beams_NNNNNN.vtu`; nothing else is touched) and opens
    /// the trajectory file. `disc` is the run's initial geometry.
    pub fn create(dir: &Path, disc: Disc) -> Result<FrameWriter> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
            let path = entry.map_err(io_err(dir))?.path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if path.is_file() && is_frame_file(name) {
                std::fs::remove_file(&path).map_err(io_err(&path))?;
            }
        }
        let xyz_path = dir.join(XYZ_FILE);
        let file = std::fs::File::create(&xyz_path).map_err(io_err(&xyz_path))?;
        let nb = disc.beams.len();
        Ok(FrameWriter {
            dir: dir.to_path_buf(),
            masses: disc.polygons.iter().map(|p| p.mass).collect(),
            disc,
            frames: Vec::new(),
            xyz: std::io::BufWriter::new(file),
            x_range: (f64::INFINITY, f64::NEG_INFINITY),
            bytes: 0,
            broken: vec![false; nb],
            break_time: vec![-1.0; nb],
        })
    }

    /// Writes one frame: the state `s` and the beams broken so far.
    pub fn frame(&mut self, s: &Snapshot, breaks: &[Break]) -> Result<()> {
        for b in breaks {
            if let (Some(gone), Some(t)) = (
                self.broken.get_mut(b.beam as usize),
                self.break_time.get_mut(b.beam as usize),
            ) {
                *gone = true;
                *t = b.t;
            }
        }
        let labels = label_fragments(&self.masses, &self.disc.beams, &self.broken);
        let k = self.frames.len();
        let (disc_file, beams_file) = (format!("disc_{k:06}.vtu"), format!("beams_{k:06}.vtu"));
        let polys = polygons_vtu(&self.disc, s, &labels);
        let beams = beams_vtu(&self.disc, s, &self.broken, &self.break_time);
        let xyz = xyz_frame(&self.disc, s, &labels);
        for (name, text) in [(&disc_file, &polys), (&beams_file, &beams)] {
            write_file(&self.dir.join(name), text)?;
            self.bytes += text.len() as u64;
        }
        let xyz_path = self.dir.join(XYZ_FILE);
        self.xyz
            .write_all(xyz.as_bytes())
            .map_err(io_err(&xyz_path))?;
        self.bytes += xyz.len() as u64;
        for (i, p) in self.disc.polygons.iter().enumerate() {
            self.x_range.0 = self.x_range.0.min(s.x[i] - p.r_bound);
            self.x_range.1 = self.x_range.1.max(s.x[i] + p.r_bound);
        }
        self.frames.push((s.t, disc_file, beams_file));
        Ok(())
    }

    /// Writes the plate (as wide as the polygons went, plus R either side) and the
    /// collection, and closes the trajectory.
    pub fn finish(mut self) -> Result<FramesSummary> {
        let xyz_path = self.dir.join(XYZ_FILE);
        self.xyz.flush().map_err(io_err(&xyz_path))?;
        let r = self.disc.radius;
        let (x0, x1) = if self.x_range.0 <= self.x_range.1 {
            self.x_range
        } else {
            (self.disc.center.x - r, self.disc.center.x + r)
        };
        let plate = plate_vtu(x0 - r, x1 + r, 0.2 * r);
        write_file(&self.dir.join(PLATE_FILE), &plate)?;
        let pvd_text = pvd(&self.frames);
        let pvd_path = self.dir.join(PVD_FILE);
        write_file(&pvd_path, &pvd_text)?;
        self.bytes += (plate.len() + pvd_text.len()) as u64;
        Ok(FramesSummary {
            pvd: pvd_path,
            frames: self.frames.len(),
            files: 2 * self.frames.len() + 3,
            bytes: self.bytes,
        })
    }
}

/// The opening of a VTU file with the time as field data (`TimeValue`, s).
fn vtu_head(out: &mut String, t: Option<f64>, points: usize, cells: usize) {
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n",
    );
    if let Some(t) = t {
        let _ = writeln!(
            out,
            "<FieldData>\n<DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{t:e}</DataArray>\n</FieldData>"
        );
    }
    let _ = writeln!(
        out,
        "<Piece NumberOfPoints=\"{points}\" NumberOfCells=\"{cells}\">"
    );
}

fn vtu_tail(out: &mut String) {
    out.push_str("</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
}

/// One `DataArray` of `values`, `components` per tuple, written by `put`.
fn array<T: Copy>(
    out: &mut String,
    vtk_type: &str,
    name: &str,
    components: usize,
    values: impl IntoIterator<Item = T>,
    put: impl Fn(&mut String, T),
) {
    let _ = write!(out, "<DataArray type=\"{vtk_type}\"");
    if !name.is_empty() {
        let _ = write!(out, " Name=\"{name}\"");
    }
    if components > 1 {
        let _ = write!(out, " NumberOfComponents=\"{components}\"");
    }
    out.push_str(" format=\"ascii\">\n");
    let mut col = 0;
    for v in values {
        put(out, v);
        col += 1;
        out.push(if col % (6 * components.max(1)) == 0 {
            '\n'
        } else {
            ' '
        });
    }
    out.push_str("</DataArray>\n");
}

fn put_f(out: &mut String, x: f64) {
    let _ = write!(out, "{x:e}");
}

fn put_i(out: &mut String, x: i64) {
    let _ = write!(out, "{x}");
}

/// Points (x, y, 0) and cells of one type from per-cell point lists.
fn geometry(out: &mut String, points: &[(f64, f64)], cells: &[Vec<u32>], cell_type: u8) {
    out.push_str("<Points>\n");
    array(
        out,
        "Float64",
        "",
        3,
        points.iter().flat_map(|&(x, y)| [x, y, 0.0]),
        put_f,
    );
    out.push_str("</Points>\n<Cells>\n");
    array(
        out,
        "Int64",
        "connectivity",
        1,
        cells.iter().flatten().map(|&i| i64::from(i)),
        put_i,
    );
    let offsets = cells.iter().scan(0i64, |acc, c| {
        *acc += c.len() as i64;
        Some(*acc)
    });
    array(out, "Int64", "offsets", 1, offsets, put_i);
    array(
        out,
        "UInt8",
        "types",
        1,
        cells.iter().map(|_| i64::from(cell_type)),
        put_i,
    );
    out.push_str("</Cells>\n");
}

/// The polygons at the time of `s` as VTK_POLYGON cells, with the cell fields
/// `polygon` (index), `fragment` (label at that time, 0 = largest), `mass_g`,
/// `velocity_cm_s` (3 components, z = 0), `angular_velocity_rad_s` and `rotation_rad`.
pub fn polygons_vtu(disc: &Disc, s: &Snapshot, labels: &[u32]) -> String {
    let mut points = Vec::new();
    let mut cells = Vec::with_capacity(disc.polygons.len());
    for (i, p) in disc.polygons.iter().enumerate() {
        let (sn, cs) = s.psi[i].sin_cos();
        let start = points.len() as u32;
        for l in &p.local {
            points.push((s.x[i] + cs * l.x - sn * l.y, s.y[i] + sn * l.x + cs * l.y));
        }
        cells.push((start..points.len() as u32).collect::<Vec<u32>>());
    }
    let n = cells.len();
    let mut out = String::with_capacity(64 * points.len() + 128 * n);
    vtu_head(&mut out, Some(s.t), points.len(), n);
    geometry(&mut out, &points, &cells, VTK_POLYGON);
    out.push_str("<CellData Scalars=\"fragment\" Vectors=\"velocity_cm_s\">\n");
    array(&mut out, "Int32", "polygon", 1, 0..n as i64, put_i);
    let frag = labels.iter().map(|&l| i64::from(l));
    array(&mut out, "Int32", "fragment", 1, frag, put_i);
    let mass = disc.polygons.iter().map(|p| p.mass);
    array(&mut out, "Float64", "mass_g", 1, mass, put_f);
    let vel = (0..n).flat_map(|i| [s.vx[i], s.vy[i], 0.0]);
    array(&mut out, "Float64", "velocity_cm_s", 3, vel, put_f);
    let omega = s.omega.iter().copied();
    array(
        &mut out,
        "Float64",
        "angular_velocity_rad_s",
        1,
        omega,
        put_f,
    );
    array(
        &mut out,
        "Float64",
        "rotation_rad",
        1,
        s.psi.iter().copied(),
        put_f,
    );
    out.push_str("</CellData>\n");
    vtu_tail(&mut out);
    out
}

/// Every beam at the time of `s` as a VTK_LINE between the two centres of mass, with
/// the cell fields `beam` (index), `broken` (0 or 1) and `break_time_s` (-1 while
/// intact); the points are the polygon centres, in polygon order.
pub fn beams_vtu(disc: &Disc, s: &Snapshot, broken: &[bool], break_time: &[f64]) -> String {
    let points: Vec<(f64, f64)> = s.x.iter().zip(&s.y).map(|(&x, &y)| (x, y)).collect();
    let cells: Vec<Vec<u32>> = disc.beams.iter().map(|b| vec![b.i, b.j]).collect();
    let nb = cells.len();
    let mut out = String::with_capacity(64 * points.len() + 64 * nb);
    vtu_head(&mut out, Some(s.t), points.len(), nb);
    geometry(&mut out, &points, &cells, VTK_LINE);
    out.push_str("<CellData Scalars=\"broken\">\n");
    array(&mut out, "Int32", "beam", 1, 0..nb as i64, put_i);
    let gone = broken.iter().map(|&b| i64::from(b));
    array(&mut out, "UInt8", "broken", 1, gone, put_i);
    let times = break_time.iter().copied();
    array(&mut out, "Float64", "break_time_s", 1, times, put_f);
    out.push_str("</CellData>\n");
    vtu_tail(&mut out);
    out
}

/// The plate: the rectangle from x0 to x1, cm, and from y = -depth to its surface
/// y = 0, as one VTK_QUAD.
pub fn plate_vtu(x0: f64, x1: f64, depth: f64) -> String {
    let points = [(x0, -depth), (x1, -depth), (x1, 0.0), (x0, 0.0)];
    let mut out = String::new();
    vtu_head(&mut out, None, 4, 1);
    geometry(&mut out, &points, &[vec![0, 1, 2, 3]], VTK_QUAD);
    vtu_tail(&mut out);
    out
}

/// The collection: for every frame (time, polygon file, beam file) three parts, the
/// polygons (part 0), the beams (part 1) and the plate (part 2).
pub fn pvd(frames: &[(f64, String, String)]) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for (t, disc, beams) in frames {
        for (part, name, file) in [
            (0, "disc", disc.as_str()),
            (1, "beams", beams.as_str()),
            (2, "plate", PLATE_FILE),
        ] {
            let _ = writeln!(
                out,
                "<DataSet timestep=\"{t:e}\" group=\"\" part=\"{part}\" name=\"{name}\" file=\"{file}\"/>"
            );
        }
    }
    out.push_str("</Collection>\n</VTKFile>\n");
    out
}

/// One frame of the extended-XYZ trajectory: a line per polygon centre with `id`
/// (polygon index), `pos` (cm, z = 0), `velo` (cm/s), `fragment`,
/// `angular_velocity` (rad/s) and `mass` (g); the comment line carries `Time` (s),
/// `Step` and a non-periodic box around the polygons, 1 cm thick.
pub fn xyz_frame(disc: &Disc, s: &Snapshot, labels: &[u32]) -> String {
    let n = disc.polygons.len();
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for (i, p) in disc.polygons.iter().enumerate() {
        lo = (lo.0.min(s.x[i] - p.r_bound), lo.1.min(s.y[i] - p.r_bound));
        hi = (hi.0.max(s.x[i] + p.r_bound), hi.1.max(s.y[i] + p.r_bound));
    }
    if n == 0 {
        (lo, hi) = ((0.0, 0.0), (1.0, 1.0));
    }
    let mut out = String::with_capacity(160 * n + 256);
    let _ = writeln!(out, "{n}");
    let _ = writeln!(
        out,
        "Lattice=\"{:e} 0 0 0 {:e} 0 0 0 1\" Origin=\"{:e} {:e} -0.5\" \
         Properties=id:I:1:pos:R:3:velo:R:3:fragment:I:1:angular_velocity:R:1:mass:R:1 \
         Time={:e} Step={} pbc=\"F F F\"",
        hi.0 - lo.0,
        hi.1 - lo.1,
        lo.0,
        lo.1,
        s.t,
        s.step
    );
    for (i, p) in disc.polygons.iter().enumerate() {
        let _ = writeln!(
            out,
            "{i} {:e} {:e} 0 {:e} {:e} 0 {} {:e} {:e}",
            s.x[i], s.y[i], s.vx[i], s.vy[i], labels[i], s.omega[i], p.mass
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Params;

    fn disc() -> Disc {
        Disc::build(&Params {
            radius: 3.0,
            ..Params::default()
        })
        .unwrap()
    }

    fn at_rest(d: &Disc, t: f64) -> Snapshot {
        let n = d.polygons.len();
        Snapshot {
            t,
            step: 7,
            x: d.polygons.iter().map(|p| p.center.x).collect(),
            y: d.polygons.iter().map(|p| p.center.y).collect(),
            psi: vec![0.0; n],
            vx: vec![1.5; n],
            vy: vec![-0.1 + 0.2; n],
            omega: vec![0.25; n],
            broken: vec![],
        }
    }

    /// The text between `<DataArray ... Name="name" ...>` and `</DataArray>`, split.
    fn values(xml: &str, name: &str) -> Vec<String> {
        let start = xml.find(&format!("Name=\"{name}\"")).expect(name);
        let body = &xml[start..];
        let body = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
        body.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn polygon_file_has_a_cell_per_polygon_and_exact_fields() {
        let d = disc();
        let s = at_rest(&d, 1.25e-4);
        let labels: Vec<u32> = (0..d.polygons.len() as u32).map(|i| i % 3).collect();
        let x = polygons_vtu(&d, &s, &labels);
        let n = d.polygons.len();
        assert!(x.contains(&format!("NumberOfCells=\"{n}\"")), "{x}");
        let nv: usize = d.polygons.iter().map(|p| p.local.len()).sum();
        assert!(x.contains(&format!("NumberOfPoints=\"{nv}\"")));
        assert_eq!(values(&x, "connectivity").len(), nv);
        let offsets = values(&x, "offsets");
        assert_eq!(offsets.len(), n);
        assert_eq!(offsets.last().unwrap(), &nv.to_string());
        assert!(values(&x, "types").iter().all(|t| t == "7"));
        let frag = values(&x, "fragment");
        assert_eq!(frag[4], "1");
        let vel = values(&x, "velocity_cm_s");
        assert_eq!(vel.len(), 3 * n);
        // Shortest round trip: 0.1 + 0.2 - 0.1... comes back bit for bit.
        assert_eq!(
            vel[1].parse::<f64>().unwrap().to_bits(),
            (-0.1f64 + 0.2).to_bits()
        );
        assert_eq!(values(&x, "TimeValue"), vec!["1.25e-4"]);
        assert_eq!(
            x.matches("<DataArray").count(),
            x.matches("</DataArray>").count()
        );
    }

    #[test]
    fn beam_file_has_every_beam_with_its_break_time() {
        let d = disc();
        let s = at_rest(&d, 2e-4);
        let nb = d.beams.len();
        let mut broken = vec![false; nb];
        let mut times = vec![-1.0; nb];
        broken[2] = true;
        times[2] = 1.5e-4;
        let x = beams_vtu(&d, &s, &broken, &times);
        assert!(x.contains(&format!("NumberOfCells=\"{nb}\"")));
        assert_eq!(values(&x, "connectivity").len(), 2 * nb);
        assert_eq!(values(&x, "connectivity")[4], d.beams[2].i.to_string());
        assert!(values(&x, "types").iter().all(|t| t == "3"));
        assert_eq!(values(&x, "broken")[2], "1");
        assert_eq!(values(&x, "break_time_s")[2], "1.5e-4");
        assert_eq!(values(&x, "break_time_s")[0], "-1e0");
    }

    #[test]
    fn collection_lists_three_parts_per_frame_and_xyz_a_line_per_polygon() {
        let frames = vec![
            (
                0.0,
                "disc_000000.vtu".to_string(),
                "beams_000000.vtu".to_string(),
            ),
            (
                1e-5,
                "disc_000001.vtu".to_string(),
                "beams_000001.vtu".to_string(),
            ),
        ];
        let p = pvd(&frames);
        assert_eq!(p.matches("<DataSet").count(), 6);
        assert_eq!(p.matches("file=\"plate.vtu\"").count(), 2);
        assert!(p.contains("timestep=\"1e-5\" group=\"\" part=\"1\""), "{p}");
        let d = disc();
        let s = at_rest(&d, 3e-4);
        let labels = vec![0; d.polygons.len()];
        let xyz = xyz_frame(&d, &s, &labels);
        let lines: Vec<&str> = xyz.lines().collect();
        assert_eq!(lines[0], d.polygons.len().to_string());
        assert_eq!(lines.len(), d.polygons.len() + 2);
        assert!(lines[1].contains("Time=3e-4 Step=7"), "{}", lines[1]);
        // id + pos(3) + velo(3) + fragment + angular_velocity + mass.
        assert!(lines[2..].iter().all(|l| l.split(' ').count() == 10));
        let plate = plate_vtu(-5.0, 5.0, 1.0);
        assert!(plate.contains("NumberOfCells=\"1\"") && plate.contains(">\n9 </DataArray>"));
    }

    #[test]
    fn only_frame_files_are_cleared() {
        assert!(is_frame_file("disc_000012.vtu"));
        assert!(is_frame_file("beams_999999.vtu"));
        assert!(!is_frame_file("disc_12.vtu"));
        assert!(!is_frame_file("mine.vtu"));
        assert!(!is_frame_file("disc_000012.vtu.bak"));
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("disc_000099.vtu"), "old").unwrap();
        std::fs::write(dir.path().join("notes.txt"), "keep").unwrap();
        let mut w = FrameWriter::create(dir.path(), disc()).unwrap();
        let s = at_rest(&w.disc, 0.0);
        w.frame(&s, &[]).unwrap();
        let sum = w.finish().unwrap();
        assert_eq!(sum.frames, 1);
        assert!(!dir.path().join("disc_000099.vtu").exists());
        assert!(dir.path().join("notes.txt").exists());
        for f in [
            "disc_000000.vtu",
            "beams_000000.vtu",
            PLATE_FILE,
            PVD_FILE,
            XYZ_FILE,
        ] {
            assert!(dir.path().join(f).exists(), "{f}");
        }
        let total: u64 = std::fs::read_dir(dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name() != "notes.txt")
            .map(|e| e.metadata().unwrap().len())
            .sum();
        assert_eq!(total, sum.bytes);
    }
}
