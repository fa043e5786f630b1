//! Particle CSV files: header `x,y,z,radius` plus optional `id,vx,vy,vz,wx,wy,wz,fixed`
//! (SI units; `fixed` is 0/1 or true/false). Unknown columns, missing values, NaN or Inf and
//! non-positive radii are errors naming the file, line and column.

use std::path::Path;

use glam::DVec3;

use crate::config::ConfigError;

/// One row of a particle file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleRow {
    pub id: Option<u32>,
    pub pos: DVec3,
    pub radius: f64,
    pub vel: DVec3,
    pub omega: DVec3,
    pub fixed: bool,
}

const REQUIRED: [&str; 4] = ["x", "y", "z", "radius"];
const OPTIONAL: [&str; 8] = ["id", "vx", "vy", "vz", "wx", "wy", "wz", "fixed"];

pub fn read_particle_file(path: &Path) -> Result<Vec<ParticleRow>, ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io { file: file.clone(), source })?;
    parse_particle_csv(&text, &file)
}

pub fn parse_particle_csv(text: &str, file: &str) -> Result<Vec<ParticleRow>, ConfigError> {
    let csv_err = |line: u64, message: String| ConfigError::Csv { file: file.to_owned(), line, message };
    if text.trim().is_empty() {
        return Err(csv_err(1, "empty file: expected a header `x,y,z,radius[,id,vx,vy,vz,wx,wy,wz,fixed]`".into()));
    }
    let mut reader = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let headers = reader.headers().map_err(|e| csv_err(1, format!("bad header: {e}")))?.clone();
    let mut col = std::collections::HashMap::new();
    for (k, h) in headers.iter().enumerate() {
        if !REQUIRED.contains(&h) && !OPTIONAL.contains(&h) {
            return Err(csv_err(
                1,
                format!("unknown column `{h}`; allowed: {}", [&REQUIRED[..], &OPTIONAL[..]].concat().join(", ")),
            ));
        }
        if col.insert(h.to_owned(), k).is_some() {
            return Err(csv_err(1, format!("column `{h}` appears twice")));
        }
    }
    for r in REQUIRED {
        if !col.contains_key(r) {
            return Err(csv_err(1, format!("missing required column `{r}` (header needs x,y,z,radius)")));
        }
    }
    let mut rows = Vec::new();
    let mut ids = std::collections::HashSet::new();
    for (k, record) in reader.records().enumerate() {
        let line = k as u64 + 2;
        let record = record.map_err(|e| csv_err(line, e.to_string()))?;
        let num = |name: &str| -> Result<f64, ConfigError> {
            let Some(&c) = col.get(name) else {
                return Ok(0.0);
            };
            let s = record.get(c).ok_or_else(|| csv_err(line, format!("missing value for `{name}`")))?;
            let v: f64 = s.parse().map_err(|_| csv_err(line, format!("column `{name}`: `{s}` is not a number")))?;
            if !v.is_finite() {
                return Err(csv_err(line, format!("column `{name}`: {s} is not finite")));
            }
            Ok(v)
        };
        let radius = num("radius")?;
        if radius <= 0.0 {
            return Err(csv_err(line, format!("column `radius`: {radius} must be > 0 [m]")));
        }
        let id = match col.get("id") {
            None => None,
            Some(&c) => {
                let s = record.get(c).unwrap_or("");
                let id: u32 = s
                    .parse()
                    .map_err(|_| csv_err(line, format!("column `id`: `{s}` is not an integer in [0, 4294967295]")))?;
                if !ids.insert(id) {
                    return Err(csv_err(line, format!("column `id`: {id} appears twice")));
                }
                Some(id)
            }
        };
        let fixed = match col.get("fixed") {
            None => false,
            Some(&c) => match record.get(c).unwrap_or("") {
                "0" | "false" => false,
                "1" | "true" => true,
                s => {
                    return Err(csv_err(line, format!("column `fixed`: `{s}` must be 0, 1, true or false")));
                }
            },
        };
        rows.push(ParticleRow {
            id,
            pos: DVec3::new(num("x")?, num("y")?, num("z")?),
            radius,
            vel: DVec3::new(num("vx")?, num("vy")?, num("vz")?),
            omega: DVec3::new(num("wx")?, num("wy")?, num("wz")?),
            fixed,
        });
    }
    if rows.is_empty() {
        return Err(csv_err(2, "no particles (header only)".into()));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_required_and_optional_columns() {
        let rows = parse_particle_csv("id,x,y,z,radius,vx,fixed\n7,1,2,3,0.5,0.25,1\n", "t.csv").unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].id, Some(7));
        assert_eq!(rows[0].pos, DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(rows[0].vel.x, 0.25);
        assert!(rows[0].fixed);
    }

    #[test]
    fn nan_is_rejected_with_line_and_column() {
        let e = parse_particle_csv("x,y,z,radius\n0,0,0,1\n0,NaN,0,1\n", "t.csv").unwrap_err().to_string();
        assert!(e.contains("t.csv, line 3") && e.contains("`y`"), "{e}");
    }

    #[test]
    fn unknown_column_is_rejected() {
        let e = parse_particle_csv("x,y,z,r\n0,0,0,1\n", "t.csv").unwrap_err().to_string();
        assert!(e.contains("unknown column `r`"), "{e}");
    }
}
