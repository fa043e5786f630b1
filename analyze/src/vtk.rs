//! `analyze vtk`: a run as VTK XML files and `.pvd` time series for ParaView (and any other
//! VTK-based viewer), one snapshot at a time.
//!
//! Files written into the output folder:
//! - `particles_NNNNNN.vtu` per particle snapshot: the particles as points with one vertex cell
//!   each, point arrays `radius_m`, `id`, `kind` (0 free, 1 glued to a wall, 2 fixed: a
//!   prescribed particle of the scene's particle file), `velocity_m_per_s`, `omega_rad_per_s`,
//!   `omega_over_Omega` (split-bottom scenes: (x v_y − y v_x)/r² over Ω = 2π f_o, 0 at r = 0)
//!   and `shear_rate_per_s` (the time-averaged γ̇ of the particle's (r, z) bin from
//!   `analysis::analyze_run` with default options; NaN where that bin holds no field);
//! - `contacts_NNNNNN.vtu` per contact snapshot: one line cell per contact between the two
//!   centres (the partner's periodic image across a sector face, r_i − branch, so no line
//!   crosses the cell; for a wall contact from the centre to the contact point), cell arrays
//!   `f_n_N`, `f_t_N`, `f_star` (|f_n| over the mean |f_n| of all the snapshot's contacts,
//!   wall contacts included), `sliding` (0/1), `wall` (0/1), `particle_i`, `partner`;
//! - `walls.vtp`: the walls as surfaces at t = 0 (cylinders over the sector as quads, the
//!   split bottom as two annular sectors, planes of box scenes as a rectangle over the domain)
//!   with the cell arrays `rotating` (0/1) and `wall` (index in the scene);
//! - `particles.pvd`, `contacts.pvd`: the series, `timestep` = simulated time [s].
//!
//! Particles and contacts are UnstructuredGrid files (`.vtu`) rather than PolyData because
//! that is the XML dataset type meshio, the independent reader of the test suite, reads;
//! ParaView treats both alike. Data are inline base64 "binary" (little-endian, UInt64 headers,
//! f64 exactly as logged); every file also carries its time as the field array `TimeValue`.

use std::collections::{BTreeMap, HashSet};
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use shearcell_proto::{LogReader, Topic, v1};

use crate::analysis::{Options, RunResult, analyze_run};
use crate::cg::Statics;
use crate::export::Selection;

// ---------------------------------------------------------------------------------------------
// The writer: VTK XML with inline base64 data.

/// The values of one data array (little-endian on disk).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Values<'a> {
    F64(&'a [f64]),
    I64(&'a [i64]),
    U32(&'a [u32]),
    U8(&'a [u8]),
}

impl Values<'_> {
    pub fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I64(v) => v.len(),
            Values::U32(v) => v.len(),
            Values::U8(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// VTK's name of the type.
    pub fn vtk_type(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
            Values::U32(_) => "UInt32",
            Values::U8(_) => "UInt8",
        }
    }

    /// The UInt64 byte count followed by the data, little-endian: what VTK base64-encodes.
    fn block(&self) -> Vec<u8> {
        let size = match self {
            Values::F64(_) | Values::I64(_) => 8,
            Values::U32(_) => 4,
            Values::U8(_) => 1,
        };
        let mut b = Vec::with_capacity(8 + size * self.len());
        b.extend_from_slice(&((size * self.len()) as u64).to_le_bytes());
        match self {
            Values::F64(v) => v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes())),
            Values::I64(v) => v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes())),
            Values::U32(v) => v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes())),
            Values::U8(v) => b.extend_from_slice(v),
        }
        b
    }
}

/// A named point or cell array with `components` values per point or cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Array<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: Values<'a>,
}

impl<'a> Array<'a> {
    pub fn scalars(name: &'a str, values: Values<'a>) -> Self {
        Self { name, components: 1, values }
    }

    pub fn vectors(name: &'a str, values: &'a [f64]) -> Self {
        Self { name, components: 3, values: Values::F64(values) }
    }
}

/// The cells of a piece, which also fix the dataset type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cells<'a> {
    /// UnstructuredGrid: one vertex cell per point.
    Vertices,
    /// UnstructuredGrid: a line cell joining points 2k and 2k + 1.
    Segments,
    /// PolyData: polygons, each the points `connectivity[offsets[k-1]..offsets[k]]`.
    Polygons { connectivity: &'a [i64], offsets: &'a [i64] },
}

/// One dataset: points (x, y, z packed), cells, point and cell arrays, an optional time.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece<'a> {
    pub points: &'a [f64],
    pub cells: Cells<'a>,
    pub point_data: Vec<Array<'a>>,
    pub cell_data: Vec<Array<'a>>,
    pub time_s: Option<f64>,
}

impl Piece<'_> {
    pub fn points(&self) -> usize {
        self.points.len() / 3
    }

    pub fn cells(&self) -> usize {
        match self.cells {
            Cells::Vertices => self.points(),
            Cells::Segments => self.points() / 2,
            Cells::Polygons { offsets, .. } => offsets.len(),
        }
    }
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], chunk.get(1).copied().unwrap_or(0), chunk.get(2).copied().unwrap_or(0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        let sym = |shift: u32| ALPHABET[((n >> shift) & 63) as usize] as char;
        out.push(sym(18));
        out.push(sym(12));
        out.push(if chunk.len() > 1 { sym(6) } else { '=' });
        out.push(if chunk.len() > 2 { sym(0) } else { '=' });
    }
    out
}

/// Decodes standard base64; whitespace is skipped, anything else outside the alphabet is an
/// error.
pub fn base64_decode(text: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in text.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            b'=' => break,
            c if c.is_ascii_whitespace() => continue,
            c => return Err(format!("byte {c:#04x} is not base64")),
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn data_array(w: &mut impl Write, indent: &str, name: &str, components: usize, values: Values) -> io::Result<()> {
    write!(
        w,
        "{indent}<DataArray type=\"{}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"binary\">",
        values.vtk_type()
    )?;
    w.write_all(base64(&values.block()).as_bytes())?;
    writeln!(w, "</DataArray>")
}

fn arrays(w: &mut impl Write, tag: &str, list: &[Array], count: usize) -> io::Result<()> {
    writeln!(w, "      <{tag}>")?;
    for a in list {
        if a.components == 0 || a.values.len() != a.components * count {
            return Err(invalid(format!(
                "array {}: {} values for {count} entries of {} components",
                a.name,
                a.values.len(),
                a.components
            )));
        }
        data_array(w, "        ", a.name, a.components, a.values)?;
    }
    writeln!(w, "      </{tag}>")
}

/// Writes one piece as a VTK XML file: UnstructuredGrid for vertices and segments, PolyData for
/// polygons.
pub fn write_piece(w: &mut impl Write, piece: &Piece) -> io::Result<()> {
    if !piece.points.len().is_multiple_of(3) {
        return Err(invalid(format!("{} point coordinates are not (x, y, z) triples", piece.points.len())));
    }
    let (n_points, n_cells) = (piece.points(), piece.cells());
    let dataset = match piece.cells {
        Cells::Vertices => "UnstructuredGrid",
        Cells::Segments if n_points.is_multiple_of(2) => "UnstructuredGrid",
        Cells::Segments => return Err(invalid(format!("{n_points} points cannot be joined in pairs"))),
        Cells::Polygons { connectivity, offsets } => {
            let mut last = 0;
            for &o in offsets {
                if o < last + 3 || o as usize > connectivity.len() {
                    return Err(invalid(format!(
                        "polygon offsets {offsets:?} do not fit {} indices",
                        connectivity.len()
                    )));
                }
                last = o;
            }
            if last as usize != connectivity.len() || connectivity.iter().any(|&c| c < 0 || c as usize >= n_points) {
                return Err(invalid("polygon connectivity out of range".into()));
            }
            "PolyData"
        }
    };
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(w, "<VTKFile type=\"{dataset}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">")?;
    writeln!(w, "  <{dataset}>")?;
    if let Some(t) = piece.time_s {
        writeln!(w, "    <FieldData>")?;
        writeln!(
            w,
            "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{t:?}</DataArray>"
        )?;
        writeln!(w, "    </FieldData>")?;
    }
    match piece.cells {
        Cells::Polygons { .. } => writeln!(
            w,
            "    <Piece NumberOfPoints=\"{n_points}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{n_cells}\">"
        )?,
        _ => writeln!(w, "    <Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{n_cells}\">")?,
    }
    arrays(w, "PointData", &piece.point_data, n_points)?;
    arrays(w, "CellData", &piece.cell_data, n_cells)?;
    writeln!(w, "      <Points>")?;
    data_array(w, "        ", "Points", 3, Values::F64(piece.points))?;
    writeln!(w, "      </Points>")?;
    match piece.cells {
        Cells::Polygons { connectivity, offsets } => {
            writeln!(w, "      <Polys>")?;
            data_array(w, "        ", "connectivity", 1, Values::I64(connectivity))?;
            data_array(w, "        ", "offsets", 1, Values::I64(offsets))?;
            writeln!(w, "      </Polys>")?;
        }
        Cells::Vertices | Cells::Segments => {
            let per = if piece.cells == Cells::Vertices { 1 } else { 2 };
            let connectivity: Vec<i64> = (0..n_points as i64).collect();
            let offsets: Vec<i64> = (1..=n_cells as i64).map(|k| per * k).collect();
            let types = vec![if per == 1 { VTK_VERTEX } else { VTK_LINE }; n_cells];
            writeln!(w, "      <Cells>")?;
            data_array(w, "        ", "connectivity", 1, Values::I64(&connectivity))?;
            data_array(w, "        ", "offsets", 1, Values::I64(&offsets))?;
            data_array(w, "        ", "types", 1, Values::U8(&types))?;
            writeln!(w, "      </Cells>")?;
        }
    }
    writeln!(w, "    </Piece>")?;
    writeln!(w, "  </{dataset}>")?;
    writeln!(w, "</VTKFile>")
}

/// VTK cell type codes.
pub const VTK_VERTEX: u8 = 1;
pub const VTK_LINE: u8 = 3;

/// Writes a ParaView collection (`.pvd`): one data set per (time [s], file relative to the
/// collection).
pub fn write_collection(w: &mut impl Write, entries: &[(f64, String)]) -> io::Result<()> {
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(w, "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">")?;
    writeln!(w, "  <Collection>")?;
    for (t, file) in entries {
        if file.contains(['"', '<', '>', '&']) {
            return Err(invalid(format!("file name {file:?} needs XML escaping")));
        }
        writeln!(w, "    <DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{file}\"/>")?;
    }
    writeln!(w, "  </Collection>")?;
    writeln!(w, "</VTKFile>")
}

// ---------------------------------------------------------------------------------------------
// Reading back what the writer wrote (for the tests; not a general VTK reader).

/// One data array read back, values widened to f64.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadArray {
    /// The enclosing element: `Points`, `PointData`, `CellData`, `Cells`, `Polys`, `FieldData`.
    pub section: String,
    pub name: String,
    pub vtk_type: String,
    pub components: usize,
    pub values: Vec<f64>,
}

/// A file read back: its type, the `Piece` attributes, the arrays, and a collection's data sets.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadBack {
    pub file_type: String,
    pub piece: BTreeMap<String, String>,
    pub arrays: Vec<ReadArray>,
    pub datasets: Vec<BTreeMap<String, String>>,
}

impl ReadBack {
    pub fn array(&self, section: &str, name: &str) -> Option<&ReadArray> {
        self.arrays.iter().find(|a| a.section == section && a.name == name)
    }

    /// Names of the arrays of a section, in file order.
    pub fn names(&self, section: &str) -> Vec<&str> {
        self.arrays.iter().filter(|a| a.section == section).map(|a| a.name.as_str()).collect()
    }

    /// A numeric `Piece` attribute (`NumberOfPoints`, `NumberOfCells`, `NumberOfPolys`).
    pub fn count(&self, attribute: &str) -> Option<usize> {
        self.piece.get(attribute)?.parse().ok()
    }
}

fn attributes(tag: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut rest = tag;
    while let Some(eq) = rest.find("=\"") {
        let key = rest[..eq].trim().rsplit(char::is_whitespace).next().unwrap_or("").to_owned();
        let after = &rest[eq + 2..];
        let Some(end) = after.find('"') else { break };
        out.insert(key, after[..end].to_owned());
        rest = &after[end + 1..];
    }
    out
}

fn decode_values(vtk_type: &str, format: &str, text: &str) -> Result<Vec<f64>, String> {
    if format == "ascii" {
        return text.split_whitespace().map(|s| s.parse::<f64>().map_err(|e| format!("`{s}`: {e}"))).collect();
    }
    if format != "binary" {
        return Err(format!("format {format:?} is not read back"));
    }
    let bytes = base64_decode(text.trim())?;
    if bytes.len() < 8 {
        return Err("binary block shorter than its header".into());
    }
    let (head, data) = bytes.split_at(8);
    let n = u64::from_le_bytes(head.try_into().expect("8 bytes")) as usize;
    if n != data.len() {
        return Err(format!("header says {n} bytes, block holds {}", data.len()));
    }
    let conv = |size: usize, f: &dyn Fn(&[u8]) -> f64| -> Result<Vec<f64>, String> {
        if !n.is_multiple_of(size) {
            return Err(format!("{n} bytes are not whole {vtk_type} values"));
        }
        Ok(data.chunks_exact(size).map(f).collect())
    };
    match vtk_type {
        "Float64" => conv(8, &|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))),
        "Int64" => conv(8, &|c| i64::from_le_bytes(c.try_into().expect("8 bytes")) as f64),
        "UInt32" => conv(4, &|c| f64::from(u32::from_le_bytes(c.try_into().expect("4 bytes")))),
        "UInt8" => conv(1, &|c| f64::from(c[0])),
        t => Err(format!("type {t} is not read back")),
    }
}

/// Parses a file written by `write_piece` or `write_collection`.
pub fn read_back(text: &str) -> Result<ReadBack, String> {
    let mut out = ReadBack::default();
    let mut stack: Vec<String> = Vec::new();
    let mut pos = 0;
    while let Some(start) = text[pos..].find('<').map(|k| pos + k) {
        let end = text[start..].find('>').map(|k| start + k).ok_or("unterminated tag")?;
        let tag = &text[start + 1..end];
        pos = end + 1;
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            match stack.pop() {
                Some(open) if open == name.trim() => continue,
                open => return Err(format!("</{name}> closes {open:?}")),
            }
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name = tag.split_whitespace().next().unwrap_or("").to_owned();
        let attrs = attributes(&tag[name.len()..]);
        match name.as_str() {
            "VTKFile" => out.file_type = attrs.get("type").cloned().unwrap_or_default(),
            "Piece" => out.piece = attrs.clone(),
            "DataSet" => out.datasets.push(attrs.clone()),
            _ => {}
        }
        if self_closing {
            continue;
        }
        if name == "DataArray" {
            let close = text[pos..].find("</DataArray>").map(|k| pos + k).ok_or("unterminated DataArray")?;
            let get = |k: &str| attrs.get(k).cloned().unwrap_or_default();
            let vtk_type = get("type");
            let values = decode_values(&vtk_type, &get("format"), &text[pos..close])
                .map_err(|e| format!("DataArray {}: {e}", get("Name")))?;
            out.arrays.push(ReadArray {
                section: stack.last().cloned().unwrap_or_default(),
                name: get("Name"),
                vtk_type,
                components: get("NumberOfComponents").parse().unwrap_or(1),
                values,
            });
            pos = close + "</DataArray>".len();
            continue;
        }
        stack.push(name);
    }
    if !stack.is_empty() {
        return Err(format!("unclosed elements {stack:?}"));
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// A run as files.

/// What `write_run` does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VtkOptions {
    /// Snapshots of each channel to write.
    pub snapshots: Selection,
    /// Show progress bars on stderr (the caller passes whether stderr is a terminal).
    pub progress: bool,
}

/// What was written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VtkSummary {
    pub particle_files: usize,
    pub contact_files: usize,
    pub wall_facets: usize,
    /// Bytes of every file written.
    pub bytes: u64,
    /// Whether the optional particle arrays were written.
    pub omega_over_omega: bool,
    pub shear_rate: bool,
    /// Seconds spent on the field analysis and on writing the snapshots.
    pub analysis_s: f64,
    pub writing_s: f64,
    /// What the user should know: arrays left out and why, kinds that could not be told.
    pub notes: Vec<String>,
}

impl VtkSummary {
    /// One line for the terminal.
    pub fn describe(&self, out: &Path) -> String {
        let snaps = self.particle_files + self.contact_files;
        format!(
            "wrote {}: {} particle and {} contact files (particles.pvd, contacts.pvd), walls.vtp ({} facets); \
             {:.1} MB, {:.1} ms per snapshot file{}",
            out.display(),
            self.particle_files,
            self.contact_files,
            self.wall_facets,
            self.bytes as f64 / 1e6,
            1e3 * self.writing_s / snaps.max(1) as f64,
            if self.analysis_s > 0.0 { format!(", field analysis {:.1} s", self.analysis_s) } else { String::new() }
        )
    }
}

/// Pass 1: the logs in run order, the first scene, the snapshots of each channel and the top of
/// the bed in the first particle snapshot.
struct Scan {
    logs: Vec<PathBuf>,
    scene: v1::Scene,
    /// (log, log time [ns]) of every particle and contact snapshot, in time order, each step once.
    particles: Vec<(usize, u64)>,
    contacts: Vec<(usize, u64)>,
    top_m: Option<f64>,
}

fn scan(logs: &[PathBuf]) -> anyhow::Result<Scan> {
    let scenes = crate::analysis::run_parts(logs)?;
    let scene = scenes[0].2.clone();
    let logs: Vec<PathBuf> = scenes.into_iter().map(|(_, l, _)| l).collect();
    let (mut particles, mut contacts) = (Vec::new(), Vec::new());
    let mut top_m = None;
    for (k, log) in logs.iter().enumerate() {
        let mut r = LogReader::open(log)?.with_topics(&[Topic::Particles, Topic::Contacts]);
        while let Some(m) = r.next_message()? {
            let list: &mut Vec<(usize, u64)> = if m.topic == Topic::Particles { &mut particles } else { &mut contacts };
            // A continuation repeats its parent's checkpoint step; each step is taken once.
            if list.last().is_some_and(|&(_, t)| m.log_time_ns <= t) {
                continue;
            }
            list.push((k, m.log_time_ns));
            if m.topic == Topic::Particles && top_m.is_none() {
                let s: v1::ParticleStates = r.decode(&m)?;
                let statics = Statics::from_scene(&scene).map_err(anyhow::Error::msg)?;
                top_m = s
                    .position_m
                    .chunks_exact(3)
                    .zip(&s.id)
                    .map(|(p, &id)| p[2] + statics.radius_m.get(id as usize).copied().unwrap_or(0.0))
                    .reduce(f64::max);
            }
        }
    }
    Ok(Scan { logs, scene, particles, contacts, top_m })
}

fn select(all: &[(usize, u64)], selection: Selection) -> Vec<(usize, u64)> {
    match selection {
        Selection::All => all.to_vec(),
        Selection::First => all.first().copied().into_iter().collect(),
        Selection::Last => all.last().copied().into_iter().collect(),
        // Inclusive to the log's 1 ns time resolution, as `analyze export`.
        Selection::Range(a, b) => all
            .iter()
            .copied()
            .filter(|&(_, t)| {
                let t = t as f64 * 1e-9;
                t >= a - 1e-9 && t <= b + 1e-9
            })
            .collect(),
    }
}

/// Ids of the fixed (prescribed) particles: the rows with `fixed` set in the scene's particle
/// file (`particles.file`, relative to the scene file), which the log names but does not copy.
/// `Err` says why they cannot be told.
pub fn fixed_particles(scene: &v1::Scene) -> Result<HashSet<u32>, String> {
    let table: toml::Table = toml::from_str(&scene.scene_toml).map_err(|e| format!("scene TOML unreadable: {e}"))?;
    let Some(file) = table.get("particles").and_then(|p| p.get("file")).and_then(|f| f.as_str()) else {
        return Ok(HashSet::new());
    };
    let base = if scene.scene_source.starts_with("preset:") {
        PathBuf::new()
    } else {
        Path::new(&scene.scene_source).parent().map(Path::to_path_buf).unwrap_or_default()
    };
    let path = base.join(file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("particle file {}: {e}", path.display()))?;
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(text.as_bytes());
    let headers = reader.headers().map_err(|e| format!("particle file {}: {e}", path.display()))?.clone();
    let col = |name: &str| headers.iter().position(|h| h == name);
    let Some(fixed) = col("fixed") else { return Ok(HashSet::new()) };
    let id = col("id");
    let mut out = HashSet::new();
    for (k, record) in reader.records().enumerate() {
        let record = record.map_err(|e| format!("particle file {}: {e}", path.display()))?;
        if matches!(record.get(fixed), Some("1" | "true")) {
            let id = match id {
                Some(c) => record
                    .get(c)
                    .and_then(|s| s.parse().ok())
                    .ok_or_else(|| format!("particle file {}: bad id on line {}", path.display(), k + 2))?,
                None => k as u32,
            };
            out.insert(id);
        }
    }
    Ok(out)
}

fn check3(what: &str, field: &str, packed: &[f64], n: usize) -> anyhow::Result<()> {
    crate::cg::check_len(what, field, packed, n).map_err(anyhow::Error::msg)
}

/// Per-run constants the snapshot writers share.
struct RunConsts {
    statics: Statics,
    fixed: HashSet<u32>,
    omega_drive: Option<f64>,
    fields: Option<RunResult>,
}

impl RunConsts {
    fn radius(&self, id: u32, what: &str) -> anyhow::Result<f64> {
        let k = id as usize;
        if !self.statics.known.get(k).copied().unwrap_or(false) {
            bail!("{what}: particle id {id} is not in the scene");
        }
        Ok(self.statics.radius_m[k])
    }
}

fn particles_piece(ctx: &RunConsts, s: &v1::ParticleStates, w: &mut impl Write) -> anyhow::Result<()> {
    let n = s.id.len();
    let what = format!("particle snapshot at t = {} s", s.time_s);
    check3(&what, "position_m", &s.position_m, n)?;
    check3(&what, "velocity_m_per_s", &s.velocity_m_per_s, n)?;
    check3(&what, "angular_velocity_rad_per_s", &s.angular_velocity_rad_per_s, n)?;
    let mut radius = Vec::with_capacity(n);
    let mut kind = Vec::with_capacity(n);
    for &id in &s.id {
        radius.push(ctx.radius(id, &what)?);
        kind.push(if ctx.statics.glued[id as usize] {
            1
        } else if ctx.fixed.contains(&id) {
            2
        } else {
            0
        });
    }
    let omega_ratio: Option<Vec<f64>> = ctx.omega_drive.map(|omega| {
        (0..n)
            .map(|k| {
                let (p, v) = (&s.position_m[3 * k..3 * k + 3], &s.velocity_m_per_s[3 * k..3 * k + 3]);
                let r2 = p[0] * p[0] + p[1] * p[1];
                if r2 > 0.0 { (p[0] * v[1] - p[1] * v[0]) / r2 / omega } else { 0.0 }
            })
            .collect()
    });
    let shear_rate: Option<Vec<f64>> = ctx.fields.as_ref().map(|res| {
        s.position_m
            .chunks_exact(3)
            .map(|p| res.grid.index(p[0].hypot(p[1]), p[2]).map_or(f64::NAN, |b| res.fields[b].gamma_dot_per_s))
            .collect()
    });
    let mut point_data = vec![
        Array::scalars("radius_m", Values::F64(&radius)),
        Array::scalars("id", Values::U32(&s.id)),
        Array::scalars("kind", Values::U8(&kind)),
        Array::vectors("velocity_m_per_s", &s.velocity_m_per_s),
        Array::vectors("omega_rad_per_s", &s.angular_velocity_rad_per_s),
    ];
    if let Some(v) = &omega_ratio {
        point_data.push(Array::scalars("omega_over_Omega", Values::F64(v)));
    }
    if let Some(v) = &shear_rate {
        point_data.push(Array::scalars("shear_rate_per_s", Values::F64(v)));
    }
    let piece =
        Piece { points: &s.position_m, cells: Cells::Vertices, point_data, cell_data: vec![], time_s: Some(s.time_s) };
    Ok(write_piece(w, &piece)?)
}

fn contacts_piece(ctx: &RunConsts, c: &v1::Contacts, w: &mut impl Write) -> anyhow::Result<()> {
    let n = c.particle_i.len();
    let what = format!("contact snapshot at t = {} s", c.time_s);
    crate::cg::check_contact_arrays(c).map_err(anyhow::Error::msg)?;
    if c.sliding.len() != n {
        bail!("{what}: sliding must hold {n} entries");
    }
    let norm = |p: &[f64], k: usize| (p[3 * k].powi(2) + p[3 * k + 1].powi(2) + p[3 * k + 2].powi(2)).sqrt();
    let mut points = Vec::with_capacity(6 * n);
    let (mut f_n, mut f_t) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut wall = Vec::with_capacity(n);
    for k in 0..n {
        let a_i = ctx.radius(c.particle_i[k], &what)?;
        let is_wall = c.partner_kind[k] == v1::PartnerKind::Wall as i32;
        if !is_wall {
            ctx.radius(c.partner[k], &what)?;
        }
        let cp = &c.contact_point_m[3 * k..3 * k + 3];
        let branch = &c.branch_m[3 * k..3 * k + 3];
        let normal = &c.normal[3 * k..3 * k + 3];
        // Centre of i (cg.rs: contact point minus the lever), and the other end: the partner's
        // image r_i − branch (never across the cell), or the contact point on a wall.
        let lever = a_i - 0.5 * c.overlap_m[k];
        let centre: [f64; 3] =
            std::array::from_fn(|a| if is_wall { cp[a] + branch[a] } else { cp[a] + lever * normal[a] });
        let other: [f64; 3] = std::array::from_fn(|a| if is_wall { cp[a] } else { centre[a] - branch[a] });
        points.extend(centre);
        points.extend(other);
        f_n.push(norm(&c.force_normal_n, k));
        f_t.push(norm(&c.force_tangential_n, k));
        wall.push(u8::from(is_wall));
    }
    let mean = if n > 0 { f_n.iter().sum::<f64>() / n as f64 } else { 0.0 };
    let f_star: Vec<f64> = f_n.iter().map(|f| if mean > 0.0 { f / mean } else { 0.0 }).collect();
    let sliding: Vec<u8> = c.sliding.iter().map(|&s| u8::from(s)).collect();
    let cell_data = vec![
        Array::scalars("f_n_N", Values::F64(&f_n)),
        Array::scalars("f_t_N", Values::F64(&f_t)),
        Array::scalars("f_star", Values::F64(&f_star)),
        Array::scalars("sliding", Values::U8(&sliding)),
        Array::scalars("wall", Values::U8(&wall)),
        Array::scalars("particle_i", Values::U32(&c.particle_i)),
        Array::scalars("partner", Values::U32(&c.partner)),
    ];
    let piece =
        Piece { points: &points, cells: Cells::Segments, point_data: vec![], cell_data, time_s: Some(c.time_s) };
    Ok(write_piece(w, &piece)?)
}

/// Wall surfaces as polygons: (points, connectivity, offsets, rotating, wall index).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WallMesh {
    pub points: Vec<f64>,
    pub connectivity: Vec<i64>,
    pub offsets: Vec<i64>,
    pub rotating: Vec<u8>,
    pub wall: Vec<u32>,
}

impl WallMesh {
    fn polygon(&mut self, corners: &[[f64; 3]], rotating: bool, wall: usize) {
        for c in corners {
            self.connectivity.push((self.points.len() / 3) as i64);
            self.points.extend(c);
        }
        self.offsets.push(self.connectivity.len() as i64);
        self.rotating.push(u8::from(rotating));
        self.wall.push(wall as u32);
    }

    pub fn facets(&self) -> usize {
        self.offsets.len()
    }
}

fn v(x: Option<&v1::Vec3>) -> Option<[f64; 3]> {
    x.map(|x| [x.x, x.y, x.z])
}

/// The walls of the scene at t = 0 as surfaces: cylinders from z = 0 to `top_m` over the sector
/// (about 5° per quad), a plane normal to z in a split-bottom cell as annular sectors between
/// the cylinders, split at its rotation radius, any other plane as a rectangle over the domain.
/// A wall counts as rotating when it rotates about z (its rate may start later, as the split
/// bottom's does).
pub fn wall_mesh(scene: &v1::Scene, top_m: f64) -> (WallMesh, Vec<String>) {
    let mut mesh = WallMesh::default();
    let mut notes = Vec::new();
    let sb = scene.split_bottom.as_ref();
    let sector = sb.map_or(360.0, |s| s.sector_deg).clamp(1e-3, 360.0).to_radians();
    let segments = ((sector.to_degrees() / 5.0).ceil() as usize).clamp(4, 72);
    let angle = |k: usize| sector * k as f64 / segments as f64;
    let at = |r: f64, phi: f64, z: f64| [r * phi.cos(), r * phi.sin(), z];
    for (k, w) in scene.walls.iter().enumerate() {
        let rotating = w.omega_rad_per_s != 0.0 || w.velocity_m_per_s.is_none();
        let shape = v1::wall::Shape::try_from(w.shape).unwrap_or(v1::wall::Shape::Plane);
        match shape {
            v1::wall::Shape::CylinderOutside | v1::wall::Shape::CylinderInside => {
                for s in 0..segments {
                    let (a, b) = (angle(s), angle(s + 1));
                    let r = w.radius_m;
                    mesh.polygon(&[at(r, a, 0.0), at(r, b, 0.0), at(r, b, top_m), at(r, a, top_m)], rotating, k);
                }
            }
            v1::wall::Shape::Plane => {
                let (Some(p), Some(n)) = (v(w.point_m.as_ref()), v(w.normal.as_ref())) else {
                    notes.push(format!("wall {k} ({}): a plane without point or normal, not drawn", w.name));
                    continue;
                };
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                if let Some(sb) = sb.filter(|_| len > 0.0 && (n[2] / len).abs() > 1.0 - 1e-9) {
                    let z = p[2];
                    let r_min = w.rotation_r_min_m;
                    let split = r_min > sb.r_inner_m && r_min < sb.r_outer_m;
                    let rings: Vec<(f64, f64, bool)> = if split {
                        vec![(sb.r_inner_m, r_min, false), (r_min, sb.r_outer_m, rotating)]
                    } else {
                        vec![(sb.r_inner_m, sb.r_outer_m, rotating)]
                    };
                    for (r0, r1, rot) in rings {
                        for s in 0..segments {
                            let (a, b) = (angle(s), angle(s + 1));
                            mesh.polygon(&[at(r0, a, z), at(r1, a, z), at(r1, b, z), at(r0, b, z)], rot, k);
                        }
                    }
                    continue;
                }
                let Some(d) = scene.domain.as_ref() else {
                    notes.push(format!("wall {k} ({}): the scene has no domain to bound the plane, not drawn", w.name));
                    continue;
                };
                let (Some(lo), Some(hi)) = (v(d.min_m.as_ref()), v(d.max_m.as_ref())) else { continue };
                if len == 0.0 {
                    continue;
                }
                let n = n.map(|x| x / len);
                let cross = |a: [f64; 3], b: [f64; 3]| {
                    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
                };
                let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                // Tangents: from the axis least aligned with the normal.
                let axis = (0..3).min_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs())).unwrap_or(0);
                let mut e = [0.0; 3];
                e[axis] = 1.0;
                let u = cross(n, e);
                let ul = dot(u, u).sqrt();
                let u = u.map(|x| x / ul);
                let t = cross(n, u);
                let mid: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
                let off = dot(std::array::from_fn(|a| mid[a] - p[a]), n);
                let c: [f64; 3] = std::array::from_fn(|a| mid[a] - off * n[a]);
                let (mut hu, mut ht) = (0.0f64, 0.0f64);
                for corner in 0..8 {
                    let q: [f64; 3] = std::array::from_fn(|a| if corner >> a & 1 == 1 { hi[a] } else { lo[a] } - c[a]);
                    hu = hu.max(dot(q, u).abs());
                    ht = ht.max(dot(q, t).abs());
                }
                let corner =
                    |su: f64, st: f64| -> [f64; 3] { std::array::from_fn(|a| c[a] + su * hu * u[a] + st * ht * t[a]) };
                mesh.polygon(
                    &[corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)],
                    w.omega_rad_per_s != 0.0,
                    k,
                );
            }
        }
    }
    (mesh, notes)
}

fn create(path: &Path) -> anyhow::Result<BufWriter<File>> {
    let f = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    Ok(BufWriter::with_capacity(1 << 20, f))
}

fn finish(w: BufWriter<File>, path: &Path) -> anyhow::Result<u64> {
    let f = w.into_inner().map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.error()))?;
    Ok(f.metadata()?.len())
}

fn progress_bar(show: bool, len: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template(
        "vtk [{bar:30}] {pos}/{len} snapshot files, elapsed {elapsed_precise}, left {eta_precise} {msg}",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// Writes the VTK files of one run (a log and its `sim resume` continuations) into `out`.
pub fn write_run(logs: &[PathBuf], out: &Path, opts: &VtkOptions) -> anyhow::Result<VtkSummary> {
    let scan = scan(logs)?;
    let mut summary = VtkSummary::default();
    let chosen_p = select(&scan.particles, opts.snapshots);
    let chosen_c = select(&scan.contacts, opts.snapshots);
    if chosen_p.is_empty() && chosen_c.is_empty() {
        bail!("{}: no particle or contact snapshot matches the selection", scan.logs[0].display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let statics = Statics::from_scene(&scan.scene).map_err(|e| anyhow::anyhow!("{}: {e}", scan.logs[0].display()))?;
    let fixed = fixed_particles(&scan.scene).unwrap_or_else(|e| {
        summary.notes.push(format!("kind: fixed particles cannot be told ({e}); they show as kind 0"));
        HashSet::new()
    });
    let omega_drive = match &scan.scene.split_bottom {
        None => {
            summary.notes.push("omega_over_Omega left out: the scene has no split bottom".into());
            None
        }
        Some(sb) if sb.rotation_hz == 0.0 => {
            summary.notes.push("omega_over_Omega left out: the split bottom does not rotate (f_o = 0)".into());
            None
        }
        Some(sb) => Some(2.0 * std::f64::consts::PI * sb.rotation_hz),
    };
    let fields = if chosen_p.is_empty() {
        None
    } else {
        let spinner =
            if opts.progress { indicatif::ProgressBar::new_spinner() } else { indicatif::ProgressBar::hidden() };
        spinner.set_message("vtk: field analysis for shear_rate_per_s (pass over the log)");
        spinner.enable_steady_tick(std::time::Duration::from_millis(200));
        let t0 = Instant::now();
        let res = analyze_run(&scan.logs, &Options::default());
        summary.analysis_s = t0.elapsed().as_secs_f64();
        spinner.finish_and_clear();
        match res {
            Ok(r) => Some(r),
            Err(e) => {
                summary.notes.push(format!("shear_rate_per_s left out: no field analysis of this run ({e:#})"));
                None
            }
        }
    };
    summary.omega_over_omega = omega_drive.is_some() && !chosen_p.is_empty();
    summary.shear_rate = fields.is_some();
    let ctx = RunConsts { statics, fixed, omega_drive, fields };

    // Walls.
    let top =
        scan.top_m.or_else(|| scan.scene.domain.as_ref().and_then(|d| d.max_m.as_ref()).map(|m| m.z)).unwrap_or(0.0);
    let (mesh, notes) = wall_mesh(&scan.scene, top);
    summary.notes.extend(notes);
    summary.wall_facets = mesh.facets();
    let walls_path = out.join("walls.vtp");
    let mut w = create(&walls_path)?;
    write_piece(
        &mut w,
        &Piece {
            points: &mesh.points,
            cells: Cells::Polygons { connectivity: &mesh.connectivity, offsets: &mesh.offsets },
            point_data: vec![],
            cell_data: vec![
                Array::scalars("rotating", Values::U8(&mesh.rotating)),
                Array::scalars("wall", Values::U32(&mesh.wall)),
            ],
            time_s: None,
        },
    )
    .with_context(|| walls_path.display().to_string())?;
    summary.bytes += finish(w, &walls_path)?;

    // Snapshots, one at a time, in log order.
    let bar = progress_bar(opts.progress, (chosen_p.len() + chosen_c.len()) as u64);
    let mut want_p: HashSet<(usize, u64)> = chosen_p.iter().copied().collect();
    let mut want_c: HashSet<(usize, u64)> = chosen_c.iter().copied().collect();
    let (mut series_p, mut series_c) = (Vec::new(), Vec::new());
    let t0 = Instant::now();
    for (k, log) in scan.logs.iter().enumerate() {
        let mut r = LogReader::open(log)?.with_topics(&[Topic::Particles, Topic::Contacts]);
        while let Some(m) = r.next_message()? {
            let key = (k, m.log_time_ns);
            let (name, time) = match m.topic {
                Topic::Particles if want_p.remove(&key) => {
                    let s: v1::ParticleStates = r.decode(&m)?;
                    let name = format!("particles_{:06}.vtu", series_p.len());
                    let path = out.join(&name);
                    let mut w = create(&path)?;
                    particles_piece(&ctx, &s, &mut w).with_context(|| format!("{} -> {}", log.display(), name))?;
                    summary.bytes += finish(w, &path)?;
                    series_p.push((s.time_s, name.clone()));
                    (name, s.time_s)
                }
                Topic::Contacts if want_c.remove(&key) => {
                    let c: v1::Contacts = r.decode(&m)?;
                    let name = format!("contacts_{:06}.vtu", series_c.len());
                    let path = out.join(&name);
                    let mut w = create(&path)?;
                    contacts_piece(&ctx, &c, &mut w).with_context(|| format!("{} -> {}", log.display(), name))?;
                    summary.bytes += finish(w, &path)?;
                    series_c.push((c.time_s, name.clone()));
                    (name, c.time_s)
                }
                _ => continue,
            };
            bar.set_message(format!("{name} t = {time:.4} s"));
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    summary.writing_s = t0.elapsed().as_secs_f64();
    summary.particle_files = series_p.len();
    summary.contact_files = series_c.len();
    for (name, series) in [("particles.pvd", &series_p), ("contacts.pvd", &series_c)] {
        if series.is_empty() {
            summary.notes.push(format!("{name} not written: no snapshot of that channel matches the selection"));
            continue;
        }
        let path = out.join(name);
        let mut w = create(&path)?;
        write_collection(&mut w, series)?;
        summary.bytes += finish(w, &path)?;
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors_and_decodes_back() {
        for (plain, coded) in
            [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foob", "Zm9vYg=="), ("foobar", "Zm9vYmFy")]
        {
            assert_eq!(base64(plain.as_bytes()), coded);
            assert_eq!(base64_decode(coded).unwrap(), plain.as_bytes());
        }
        let all: Vec<u8> = (0..=255).collect();
        assert_eq!(base64_decode(&base64(&all)).unwrap(), all);
        assert!(base64_decode("Zm9v*").is_err());
    }

    #[test]
    fn a_binary_block_is_the_byte_count_then_the_data() {
        let b = Values::U32(&[1, 2]).block();
        assert_eq!(&b[..8], &8u64.to_le_bytes());
        assert_eq!(&b[8..], &[1, 0, 0, 0, 2, 0, 0, 0]);
        assert_eq!(Values::F64(&[]).block(), 0u64.to_le_bytes());
    }

    #[test]
    fn an_unstructured_grid_of_segments_reads_back() {
        let points = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 1.5];
        let force = [0.5, f64::NAN];
        let flags = [0u8, 1];
        let piece = Piece {
            points: &points,
            cells: Cells::Segments,
            point_data: vec![],
            cell_data: vec![
                Array::scalars("f_n_N", Values::F64(&force)),
                Array::scalars("sliding", Values::U8(&flags)),
            ],
            time_s: Some(0.1 + 0.2),
        };
        let mut out = Vec::new();
        write_piece(&mut out, &piece).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\""));
        let r = read_back(&text).unwrap();
        assert_eq!(r.file_type, "UnstructuredGrid");
        assert_eq!((r.count("NumberOfPoints"), r.count("NumberOfCells")), (Some(4), Some(2)));
        assert_eq!(r.names("CellData"), ["f_n_N", "sliding"]);
        assert_eq!(r.array("Points", "Points").unwrap().values, points);
        let f = &r.array("CellData", "f_n_N").unwrap().values;
        assert_eq!(f[0], 0.5);
        assert!(f[1].is_nan());
        assert_eq!(r.array("Cells", "types").unwrap().values, [3.0, 3.0]);
        assert_eq!(r.array("Cells", "offsets").unwrap().values, [2.0, 4.0]);
        assert_eq!(r.array("Cells", "connectivity").unwrap().values, [0.0, 1.0, 2.0, 3.0]);
        assert_eq!(r.array("FieldData", "TimeValue").unwrap().values, [0.1 + 0.2]);
        assert_eq!(r.array("CellData", "sliding").unwrap().vtk_type, "UInt8");
    }

    #[test]
    fn vertices_and_polygons_and_their_checks() {
        let points = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0];
        let id = [7u32, 8, 9, 10];
        let mut out = Vec::new();
        let piece = Piece {
            points: &points,
            cells: Cells::Vertices,
            point_data: vec![Array::scalars("id", Values::U32(&id))],
            cell_data: vec![],
            time_s: None,
        };
        write_piece(&mut out, &piece).unwrap();
        let r = read_back(std::str::from_utf8(&out).unwrap()).unwrap();
        assert_eq!(r.array("PointData", "id").unwrap().values, [7.0, 8.0, 9.0, 10.0]);
        assert_eq!(r.array("Cells", "types").unwrap().values, [1.0; 4]);
        assert!(r.array("FieldData", "TimeValue").is_none());

        let (conn, offs) = ([0i64, 1, 2, 3], [4i64]);
        let quad = Piece {
            points: &points,
            cells: Cells::Polygons { connectivity: &conn, offsets: &offs },
            point_data: vec![],
            cell_data: vec![Array::scalars("rotating", Values::U8(&[1]))],
            time_s: None,
        };
        let mut out = Vec::new();
        write_piece(&mut out, &quad).unwrap();
        let r = read_back(std::str::from_utf8(&out).unwrap()).unwrap();
        assert_eq!(r.file_type, "PolyData");
        assert_eq!(r.count("NumberOfPolys"), Some(1));
        assert_eq!(r.array("Polys", "offsets").unwrap().values, [4.0]);

        // Wrong lengths are refused, not written.
        let bad = Piece { point_data: vec![Array::scalars("id", Values::U32(&id[..3]))], ..piece.clone() };
        assert!(write_piece(&mut Vec::new(), &bad).unwrap_err().to_string().contains("3 values for 4 entries"));
        let bad = Piece { cells: Cells::Polygons { connectivity: &conn, offsets: &[5] }, ..quad.clone() };
        assert!(write_piece(&mut Vec::new(), &bad).is_err());
        let odd = Piece { points: &points[..9], cells: Cells::Segments, point_data: vec![], ..piece };
        assert!(write_piece(&mut Vec::new(), &odd).is_err());
    }

    #[test]
    fn a_collection_lists_times_and_files() {
        let mut out = Vec::new();
        write_collection(&mut out, &[(0.0, "p_000000.vtu".into()), (0.30000000000000004, "p_000001.vtu".into())])
            .unwrap();
        let r = read_back(std::str::from_utf8(&out).unwrap()).unwrap();
        assert_eq!(r.file_type, "Collection");
        assert_eq!(r.datasets.len(), 2);
        assert_eq!(r.datasets[1]["timestep"].parse::<f64>().unwrap(), 0.30000000000000004);
        assert_eq!(r.datasets[1]["file"], "p_000001.vtu");
        assert!(write_collection(&mut Vec::new(), &[(0.0, "a\"b".into())]).is_err());
    }

    fn split_bottom_scene() -> v1::Scene {
        let vec3 = |x, y, z| Some(v1::Vec3 { x, y, z });
        v1::Scene {
            split_bottom: Some(v1::SplitBottom {
                r_inner_m: 0.01,
                r_split_m: 0.03,
                r_outer_m: 0.05,
                sector_deg: 60.0,
                rotation_hz: 0.25,
                ..Default::default()
            }),
            walls: vec![
                v1::Wall {
                    shape: v1::wall::Shape::CylinderOutside as i32,
                    radius_m: 0.01,
                    velocity_m_per_s: vec3(0.0, 0.0, 0.0),
                    ..Default::default()
                },
                v1::Wall { shape: v1::wall::Shape::CylinderInside as i32, radius_m: 0.05, ..Default::default() },
                v1::Wall {
                    shape: v1::wall::Shape::Plane as i32,
                    point_m: vec3(0.0, 0.0, 0.0),
                    normal: vec3(0.0, 0.0, 1.0),
                    rotation_r_min_m: 0.03,
                    ..Default::default()
                },
            ],
            ..Default::default()
        }
    }

    #[test]
    fn split_bottom_walls_are_cylinders_and_two_annular_sectors() {
        let (mesh, notes) = wall_mesh(&split_bottom_scene(), 0.02);
        assert!(notes.is_empty());
        // 60° in 5° quads: 12 per cylinder, 12 per bottom ring.
        assert_eq!(mesh.facets(), 48);
        assert_eq!(mesh.rotating.iter().filter(|&&r| r == 1).count(), 24);
        let rot_of =
            |wall: u32, rotating: u8| mesh.wall.iter().zip(&mesh.rotating).any(|(w, r)| *w == wall && *r == rotating);
        assert!(rot_of(0, 0) && !rot_of(0, 1), "the inner cylinder is static");
        assert!(rot_of(1, 1) && !rot_of(1, 0), "the outer cylinder rotates");
        assert!(rot_of(2, 0) && rot_of(2, 1), "the bottom is split");
        // Every bottom vertex lies at r_inner, r_split or r_outer, inside the sector.
        for (k, _) in mesh.wall.iter().enumerate().filter(|(_, w)| **w == 2) {
            for &c in &mesh.connectivity[(mesh.offsets[k] - 4) as usize..mesh.offsets[k] as usize] {
                let p = &mesh.points[3 * c as usize..3 * c as usize + 3];
                let r = p[0].hypot(p[1]);
                assert!([0.01, 0.03, 0.05].iter().any(|x| (r - x).abs() < 1e-12), "r = {r}");
                let phi = p[1].atan2(p[0]).to_degrees();
                assert!((-1e-9..=60.0 + 1e-9).contains(&phi));
                assert_eq!(p[2], 0.0);
            }
        }
    }

    #[test]
    fn a_box_plane_is_a_rectangle_over_the_domain() {
        let vec3 = |x, y, z| Some(v1::Vec3 { x, y, z });
        let scene = v1::Scene {
            domain: Some(v1::Domain { min_m: vec3(0.0, 0.0, 0.0), max_m: vec3(2.0, 1.0, 3.0), ..Default::default() }),
            walls: vec![v1::Wall {
                shape: v1::wall::Shape::Plane as i32,
                point_m: vec3(0.0, 0.0, 0.5),
                normal: vec3(0.0, 0.0, 2.0),
                velocity_m_per_s: vec3(0.0, 0.0, 0.0),
                ..Default::default()
            }],
            ..Default::default()
        };
        let (mesh, _) = wall_mesh(&scene, 0.0);
        assert_eq!((mesh.facets(), mesh.rotating.as_slice()), (1, &[0u8][..]));
        let xs: Vec<f64> = mesh.points.chunks(3).map(|p| p[0]).collect();
        let ys: Vec<f64> = mesh.points.chunks(3).map(|p| p[1]).collect();
        assert!(mesh.points.chunks(3).all(|p| (p[2] - 0.5).abs() < 1e-12));
        let span = |v: &[f64]| {
            (v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max))
        };
        let ((x0, x1), (y0, y1)) = (span(&xs), span(&ys));
        assert!(
            (x0 - 0.0).abs() < 1e-12
                && (x1 - 2.0).abs() < 1e-12
                && (y0 - 0.0).abs() < 1e-12
                && (y1 - 1.0).abs() < 1e-12
        );
    }

    #[test]
    fn fixed_particles_come_from_the_scene_particle_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("p.csv"), "x,y,z,radius,id,fixed\n0,0,0,1,5,0\n0,0,3,1,9,true\n").unwrap();
        let toml_path = dir.path().join("box.toml");
        let scene = v1::Scene {
            scene_toml: "version = 1\n[particles]\nfile = \"p.csv\"\n".into(),
            scene_source: toml_path.display().to_string(),
            ..Default::default()
        };
        assert_eq!(fixed_particles(&scene).unwrap(), HashSet::from([9]));
        let missing = v1::Scene { scene_source: "/nowhere/box.toml".into(), ..scene };
        assert!(fixed_particles(&missing).unwrap_err().contains("p.csv"));
        let generated = v1::Scene { scene_toml: "[particles.generate]\ncount = 3\n".into(), ..Default::default() };
        assert!(fixed_particles(&generated).unwrap().is_empty());
    }
}
