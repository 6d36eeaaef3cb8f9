//! Wheel and rail profiles: SIMPACK `.prw`/`.prr` files (honouring their header keys) and plain
//! y–z CSV files, read into a [`Profile`].
//!
//! Coordinates of a [`Profile`] (after the header keys are applied, in metres): `y` lateral,
//! positive toward the **field side** (away from the track centre), `z` positive **downward**
//! (SIMPACK's convention). For a wheel, `z` is the increase of the radius over the nominal
//! rolling radius (the flange has large positive `z` at negative `y`); for a rail, `z` is the
//! depth below the rail's reference point. This is what the SIMPACK files of the Manchester
//! benchmark give after `mirror.y`: the S1002 flange back lies at y = −70 mm and the UIC60
//! gauge face at y ≈ −43 mm.
//!
//! SIMPACK processing (the numbered keys of the `spline` block), applied in their numbered
//! order: 1 `point.dist.min` (drop points closer than this to the previous kept point),
//! 2 `shift.y`/`shift.z`, 3 `rotate` (about x, in angle units), 4 `bound.y.*`/`bound.z.*`
//! (applied only when min < max), 5 `mirror.y`/`mirror.z`, 6 `inversion` (reverses the point
//! order), 7 `units.len.f`/`units.ang.f` (user unit per SI unit).

use std::path::Path;

/// Whether a profile is a wheel or a rail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProfileKind {
    Wheel,
    Rail,
}

/// Errors of reading a profile.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}:{line}: {message}")]
    Parse {
        path: String,
        line: usize,
        message: String,
    },
    #[error("{0}: profile has fewer than 3 usable points (y must increase along the profile)")]
    TooFewPoints(String),
    #[error("{0}")]
    Invalid(String),
}

/// How the file's coordinates map to the profile's: `y_profile = y_sign·(y_file·c − z_file·s + shift_y)/units`
/// etc. Kept so that results can be reported in the file's own coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FileTransform {
    pub shift_y: f64,
    pub shift_z: f64,
    pub rotate_rad: f64,
    pub mirror_y: bool,
    pub mirror_z: bool,
    /// User length units per metre (1000 for mm).
    pub units_len_per_m: f64,
}

impl Default for FileTransform {
    fn default() -> Self {
        Self {
            shift_y: 0.0,
            shift_z: 0.0,
            rotate_rad: 0.0,
            mirror_y: false,
            mirror_z: false,
            units_len_per_m: 1000.0,
        }
    }
}

impl FileTransform {
    fn forward(&self, y: f64, z: f64) -> (f64, f64) {
        let (y, z) = (y + self.shift_y, z + self.shift_z);
        let (s, c) = self.rotate_rad.sin_cos();
        let (y, z) = (c * y - s * z, s * y + c * z);
        let y = if self.mirror_y { -y } else { y };
        let z = if self.mirror_z { -z } else { z };
        (y / self.units_len_per_m, z / self.units_len_per_m)
    }

    /// Profile coordinates (m) back to the file's coordinates (file units).
    pub fn to_file(&self, y_m: f64, z_m: f64) -> (f64, f64) {
        let (y, z) = (y_m * self.units_len_per_m, z_m * self.units_len_per_m);
        let y = if self.mirror_y { -y } else { y };
        let z = if self.mirror_z { -z } else { z };
        let (s, c) = self.rotate_rad.sin_cos();
        let (y, z) = (c * y + s * z, -s * y + c * z);
        (y - self.shift_y, z - self.shift_z)
    }
}

/// A wheel or rail profile as a function z(y), y strictly increasing (m, see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    pub name: String,
    pub kind: ProfileKind,
    pub y_m: Vec<f64>,
    pub z_m: Vec<f64>,
    /// Mapping from the file's coordinates.
    pub file_transform: FileTransform,
    /// What building the profile changed in its input points, one sentence each naming the
    /// profile and the count (points out of order sorted, duplicate or vertical points dropped,
    /// non-finite points dropped): for the caller to print as warnings. Empty when every point
    /// was used as given.
    pub warnings: Vec<String>,
}

impl Profile {
    /// Builds a profile from points in profile coordinates (m). Points are sorted by `y`;
    /// points that do not increase `y` by more than 1 nm (vertical flanks) are dropped.
    pub fn from_points(
        name: impl Into<String>,
        kind: ProfileKind,
        points: &[(f64, f64)],
    ) -> Result<Self, ProfileError> {
        let name = name.into();
        if points.iter().any(|(y, z)| !y.is_finite() || !z.is_finite()) {
            return Err(ProfileError::Invalid(format!(
                "{name}: non-finite profile point"
            )));
        }
        let mut warnings = Vec::new();
        // A file may list its points in either direction of y; steps against the file's own
        // (majority) direction make the profile non-monotonic.
        let down = points.windows(2).filter(|w| w[1].0 < w[0].0).count();
        let up = points.windows(2).filter(|w| w[1].0 > w[0].0).count();
        let unordered = down.min(up);
        if unordered > 0 {
            warnings.push(format!(
                "{name}: {unordered} of {} points step against the profile's direction of y (non-monotonic); the points were sorted by y",
                points.len()
            ));
        }
        let mut pts = points.to_vec();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut y_m = Vec::with_capacity(pts.len());
        let mut z_m = Vec::with_capacity(pts.len());
        for (y, z) in pts {
            if y_m.last().is_none_or(|&last: &f64| y > last + 1e-9) {
                y_m.push(y);
                z_m.push(z);
            }
        }
        let dropped = points.len() - y_m.len();
        if dropped > 0 {
            warnings.push(format!("{name}: {dropped} of {} points dropped: y not more than 1 nm beyond the previous point (duplicate or vertical)", points.len()));
        }
        if y_m.len() < 3 {
            return Err(ProfileError::TooFewPoints(name));
        }
        Ok(Self {
            name,
            kind,
            y_m,
            z_m,
            file_transform: FileTransform::default(),
            warnings,
        })
    }

    /// Linear interpolation of z at `y` (clamped to the ends).
    pub fn z_at(&self, y: f64) -> f64 {
        let n = self.y_m.len();
        if y <= self.y_m[0] {
            return self.z_m[0];
        }
        if y >= self.y_m[n - 1] {
            return self.z_m[n - 1];
        }
        let i = self
            .y_m
            .partition_point(|&v| v <= y)
            .saturating_sub(1)
            .min(n - 2);
        let t = (y - self.y_m[i]) / (self.y_m[i + 1] - self.y_m[i]);
        self.z_m[i] + t * (self.z_m[i + 1] - self.z_m[i])
    }

    pub fn y_min_m(&self) -> f64 {
        self.y_m[0]
    }
    pub fn y_max_m(&self) -> f64 {
        self.y_m[self.y_m.len() - 1]
    }

    /// Reads a profile file by its extension: `.csv` as a y–z CSV of the given kind, anything
    /// else as a SIMPACK file, whose header type must then match `kind`.
    pub fn read_any(path: impl AsRef<Path>, kind: ProfileKind) -> Result<Self, ProfileError> {
        let path = path.as_ref();
        let is_csv = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        let p = if is_csv {
            Self::read_csv(path, kind)?
        } else {
            Self::read_simpack(path)?
        };
        if p.kind != kind {
            return Err(ProfileError::Invalid(format!(
                "{}: is a {:?} profile, expected a {kind:?} profile",
                path.display(),
                p.kind
            )));
        }
        Ok(p)
    }

    /// Reads a SIMPACK `.prw` (wheel) or `.prr` (rail) file.
    pub fn read_simpack(path: impl AsRef<Path>) -> Result<Self, ProfileError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse_simpack(&path.display().to_string(), &text)
    }

    /// Parses the text of a SIMPACK profile file (`name` is used in messages).
    pub fn parse_simpack(name: &str, text: &str) -> Result<Self, ProfileError> {
        let perr = |line: usize, message: String| ProfileError::Parse {
            path: name.to_string(),
            line,
            message,
        };
        let mut kind: Option<ProfileKind> = None;
        let mut tr = FileTransform {
            units_len_per_m: 1.0,
            ..FileTransform::default()
        };
        let mut units_ang = 1.0;
        let mut dist_min = 0.0;
        let (mut bymin, mut bymax, mut bzmin, mut bzmax) = (1.0, 0.0, 1.0, 0.0);
        let mut inversion = false;
        let mut in_points = false;
        let mut raw: Vec<(f64, f64)> = Vec::new();
        for (k, line) in text.lines().enumerate() {
            let lineno = k + 1;
            let body = line.split('!').next().unwrap_or("").trim();
            if body.is_empty() {
                continue;
            }
            if in_points {
                if body == "point.end" {
                    in_points = false;
                    continue;
                }
                let mut it = body.split_whitespace().map(str::parse::<f64>);
                match (it.next(), it.next()) {
                    (Some(Ok(y)), Some(Ok(z))) => raw.push((y, z)),
                    _ => {
                        return Err(perr(
                            lineno,
                            format!("expected `y z [weight]`, got `{body}`"),
                        ));
                    }
                }
                continue;
            }
            if body == "point.begin" {
                in_points = true;
                continue;
            }
            let Some((key, value)) = body.split_once('=') else {
                continue;
            };
            let key = key.trim();
            let value = value.trim().trim_matches('\'');
            let num = || {
                value
                    .parse::<f64>()
                    .map_err(|_| perr(lineno, format!("`{key}`: `{value}` is not a number")))
            };
            match key {
                // `type` appears in the header (profile type) and in the spline block (data
                // file type); only the first one, in the header, is the profile type.
                "type" if kind.is_none() => {
                    kind = Some(match num()? as i64 {
                        0 => ProfileKind::Rail,
                        1 => ProfileKind::Wheel,
                        t => return Err(perr(lineno, format!("unknown profile type {t}"))),
                    })
                }
                "point.dist.min" => dist_min = num()?,
                "shift.y" => tr.shift_y = num()?,
                "shift.z" => tr.shift_z = num()?,
                "rotate" => tr.rotate_rad = num()?,
                "bound.y.min" => bymin = num()?,
                "bound.y.max" => bymax = num()?,
                "bound.z.min" => bzmin = num()?,
                "bound.z.max" => bzmax = num()?,
                "mirror.y" => tr.mirror_y = num()? != 0.0,
                "mirror.z" => tr.mirror_z = num()? != 0.0,
                "inversion" => inversion = num()? != 0.0,
                "units.len.f" => tr.units_len_per_m = num()?,
                "units.ang.f" => units_ang = num()?,
                _ => {}
            }
        }
        let kind = kind
            .ok_or_else(|| ProfileError::Invalid(format!("{name}: no `type` key in the header")))?;
        if !(tr.units_len_per_m.is_finite()
            && tr.units_len_per_m > 0.0
            && units_ang.is_finite()
            && units_ang > 0.0)
        {
            return Err(ProfileError::Invalid(format!("{name}: bad units factors")));
        }
        tr.rotate_rad /= units_ang;
        // Non-finite points (NaN) would otherwise fall out of the distance and bounds tests
        // below without a word: dropped here, and counted for a warning.
        let n_raw = raw.len();
        raw.retain(|(y, z)| y.is_finite() && z.is_finite());
        let non_finite = n_raw - raw.len();
        // 1: minimum point distance.
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(raw.len());
        for p in raw {
            if pts.last().is_none_or(|q: &(f64, f64)| {
                ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt() >= dist_min
            }) {
                pts.push(p);
            }
        }
        // 2, 3: shift and rotate; 4: bounds (in the shifted/rotated frame); 5: mirror; 7: units.
        let mut out = Vec::with_capacity(pts.len());
        for (y, z) in pts {
            let (ys, zs) = (y + tr.shift_y, z + tr.shift_z);
            let (s, c) = tr.rotate_rad.sin_cos();
            let (yr, zr) = (c * ys - s * zs, s * ys + c * zs);
            if (bymin < bymax && !(bymin..=bymax).contains(&yr))
                || (bzmin < bzmax && !(bzmin..=bzmax).contains(&zr))
            {
                continue;
            }
            out.push(tr.forward(y, z));
        }
        // 6: inversion only reverses the order; the profile is sorted by y anyway.
        if inversion {
            out.reverse();
        }
        let mut p = Self::from_points(name, kind, &out)?;
        if non_finite > 0 {
            p.warnings.insert(
                0,
                format!("{name}: {non_finite} non-finite (NaN or infinite) points dropped"),
            );
        }
        p.file_transform = tr;
        Ok(p)
    }

    /// Reads a y–z CSV file: a header row naming the columns `y_mm,z_mm` or `y_m,z_m`
    /// (the suffix gives the unit), then one point per row; `#` starts a comment. The points
    /// must already be in profile coordinates (y toward the field side, z downward).
    pub fn read_csv(path: impl AsRef<Path>, kind: ProfileKind) -> Result<Self, ProfileError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse_csv(&path.display().to_string(), &text, kind)
    }

    /// Parses the text of a y–z CSV profile (see [`Profile::read_csv`]).
    pub fn parse_csv(name: &str, text: &str, kind: ProfileKind) -> Result<Self, ProfileError> {
        let table = read_csv_table(name, text)?;
        let (yc, fy) = table
            .column_any(&[("y_mm", 1e-3), ("y_m", 1.0)])
            .ok_or_else(|| ProfileError::Invalid(format!("{name}: no `y_mm` or `y_m` column")))?;
        let (zc, fz) = table
            .column_any(&[("z_mm", 1e-3), ("z_m", 1.0)])
            .ok_or_else(|| ProfileError::Invalid(format!("{name}: no `z_mm` or `z_m` column")))?;
        let pts: Vec<(f64, f64)> = table
            .rows
            .iter()
            .map(|r| (r[yc] * fy, r[zc] * fz))
            .collect();
        let mut p = Self::from_points(name, kind, &pts)?;
        p.file_transform = FileTransform {
            units_len_per_m: 1.0 / fy,
            ..FileTransform::default()
        };
        Ok(p)
    }

    /// Writes the profile as a y–z CSV (mm) readable by [`Profile::read_csv`].
    pub fn to_csv(&self) -> String {
        let mut s = format!(
            "# {} {:?} profile; y toward the field side, z downward (wheel: radius increase; rail: depth)\ny_mm,z_mm\n",
            self.name, self.kind
        );
        for (y, z) in self.y_m.iter().zip(&self.z_m) {
            s.push_str(&format!("{:.6},{:.6}\n", y * 1e3, z * 1e3));
        }
        s
    }
}

/// A numeric CSV table with named columns.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTable {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl CsvTable {
    /// Index of the column named `name` (trimmed, case-insensitive).
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns
            .iter()
            .position(|c| c.eq_ignore_ascii_case(name))
    }
    /// First of several alternative (name, factor) columns found.
    pub fn column_any(&self, names: &[(&str, f64)]) -> Option<(usize, f64)> {
        names
            .iter()
            .find_map(|&(n, f)| self.column(n).map(|i| (i, f)))
    }
}

/// Reads a CSV of numbers with one header row; `#` starts a comment; blank lines skipped.
pub fn read_csv_table(name: &str, text: &str) -> Result<CsvTable, ProfileError> {
    let mut columns: Option<Vec<String>> = None;
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let body = line.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let cells: Vec<&str> = body.split(',').map(str::trim).collect();
        match &columns {
            None => columns = Some(cells.iter().map(|c| c.to_string()).collect()),
            Some(cols) => {
                if cells.len() != cols.len() {
                    return Err(ProfileError::Parse {
                        path: name.into(),
                        line: k + 1,
                        message: format!("expected {} columns, got {}", cols.len(), cells.len()),
                    });
                }
                let row: Result<Vec<f64>, _> = cells.iter().map(|c| c.parse::<f64>()).collect();
                let row = row.map_err(|_| ProfileError::Parse {
                    path: name.into(),
                    line: k + 1,
                    message: format!("not a number in `{body}`"),
                })?;
                if row.iter().any(|v| !v.is_finite()) {
                    return Err(ProfileError::Parse {
                        path: name.into(),
                        line: k + 1,
                        message: "non-finite value".into(),
                    });
                }
                rows.push(row);
            }
        }
    }
    let columns = columns.ok_or_else(|| ProfileError::Invalid(format!("{name}: empty CSV")))?;
    Ok(CsvTable { columns, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(p: &str) -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("data")
            .join(p)
    }

    /// The Manchester-benchmark S1002 file after its header keys (`mirror.y = 1`, `inversion = 1`,
    /// mm units): flange back at about −70 mm (first point −69.6 mm), flange tip about 28 mm
    /// below the tread datum near y = −54 mm, tread datum z ≈ 0 at y = 0 (CONTACT's
    /// `mbench_contact_positions` note: "prw-file has flange-back at −70mm").
    #[test]
    fn reads_s1002_honouring_mirror_and_units() {
        let p = Profile::read_simpack(data("MBench_S1002_v3.prw")).unwrap();
        assert_eq!(p.kind, ProfileKind::Wheel);
        assert!((p.y_min_m() + 0.0696).abs() < 2e-4, "{}", p.y_min_m());
        assert!((p.y_max_m() - 0.060).abs() < 1e-6);
        let (imax, zmax) = p
            .z_m
            .iter()
            .enumerate()
            .fold((0, f64::MIN), |a, (i, &z)| if z > a.1 { (i, z) } else { a });
        assert!(
            (zmax - 0.028).abs() < 5e-4 && (p.y_m[imax] + 0.054).abs() < 2e-3,
            "flange tip {zmax} at {}",
            p.y_m[imax]
        );
        assert!(p.z_at(0.0).abs() < 5e-5);
        // back to file coordinates: the flange is at +y in the file
        let (yf, zf) = p.file_transform.to_file(p.y_m[imax], p.z_m[imax]);
        assert!((yf - 54.0).abs() < 2.0 && (zf - 28.0).abs() < 0.5);
    }

    /// The UIC60 rail (already canted): top at z = 0 near y = 0, gauge side at y < 0 reaching
    /// 14 mm depth at about y = −43 mm (head half-width 36 mm, 1:40 cant moving the top 7.5 mm to
    /// the field side of the head centre).
    #[test]
    fn reads_uic60_rail() {
        let p = Profile::read_simpack(data("MBench_UIC60_v3.prr")).unwrap();
        assert_eq!(p.kind, ProfileKind::Rail);
        assert!(Profile::read_any(data("MBench_UIC60_v3.prr"), ProfileKind::Wheel).is_err());
        assert!(Profile::read_any(data("missing.prr"), ProfileKind::Rail).is_err());
        let zmin = p.z_m.iter().cloned().fold(f64::MAX, f64::min);
        assert!(zmin.abs() < 1e-6);
        assert!(p.y_min_m() < -0.043 && p.y_max_m() > 0.030);
    }

    /// Header keys are honoured: shift, mirror and units change the coordinates as documented;
    /// malformed input gives an error, not a panic.
    #[test]
    fn header_keys_and_errors() {
        let txt = "header.begin\n type = 1\nheader.end\nspline.begin\n shift.y = 1\n mirror.y = 1\n units.len.f = 1000\n point.begin\n 0 0\n 10 1\n 20 4\n point.end\nspline.end\n";
        let p = Profile::parse_simpack("t", txt).unwrap();
        assert_eq!(p.y_m, vec![-0.021, -0.011, -0.001]);
        assert_eq!(p.z_m, vec![0.004, 0.001, 0.0]);
        let (yf, zf) = p.file_transform.to_file(-0.011, 0.001);
        assert!((yf - 10.0).abs() < 1e-9 && (zf - 1.0).abs() < 1e-9);
        assert!(Profile::parse_simpack("t", "type = 1\npoint.begin\n 0 x\npoint.end\n").is_err());
        assert!(Profile::parse_simpack("t", "point.begin\n 0 0\npoint.end\n").is_err());
        let c =
            Profile::parse_csv("c", "y_mm,z_mm\n0,0\n1,0.1\n2,0.4\n", ProfileKind::Wheel).unwrap();
        assert!((c.z_at(0.0015) - 0.00025).abs() < 1e-12);
        assert!(Profile::parse_csv("c", "a,b\n0,0\n", ProfileKind::Wheel).is_err());
        let back = Profile::parse_csv("c", &c.to_csv(), ProfileKind::Wheel).unwrap();
        assert_eq!(back.y_m.len(), 3);
    }

    /// Points out of order, duplicates and NaN points of a SIMPACK file are no
    /// longer changed or dropped silently: each gives a warning naming the profile and the
    /// count. Validated by counting the points written into the test input.
    #[test]
    fn dropped_and_reordered_points_are_reported() {
        let p = Profile::from_points(
            "w.csv",
            ProfileKind::Wheel,
            &[
                (0.0, 0.0),
                (0.002, 0.1),
                (0.001, 0.2),
                (0.003, 0.0),
                (0.003, 0.5),
            ],
        )
        .unwrap();
        assert_eq!(p.y_m.len(), 4);
        assert_eq!(p.warnings.len(), 2, "{:?}", p.warnings);
        assert!(
            p.warnings[0]
                .starts_with("w.csv: 1 of 5 points step against the profile's direction of y"),
            "{:?}",
            p.warnings
        );
        // A profile listed from large to small y is monotonic: reversed, not warned.
        let rev = Profile::from_points(
            "rev",
            ProfileKind::Wheel,
            &[(0.002, 0.0), (0.001, 0.1), (0.0, 0.2)],
        )
        .unwrap();
        assert!(rev.warnings.is_empty(), "{:?}", rev.warnings);
        assert!(
            p.warnings[1].starts_with("w.csv: 1 of 5 points dropped"),
            "{:?}",
            p.warnings
        );
        let clean = Profile::from_points(
            "ok",
            ProfileKind::Wheel,
            &[(0.0, 0.0), (0.001, 0.0), (0.002, 0.0)],
        )
        .unwrap();
        assert!(clean.warnings.is_empty());
        let text = "header.begin\n type = 1\nheader.end\nspline.begin\n point.begin\n 0 0\n 1 NaN\n 2 0\n 3 0\n 4 0\n point.end\nspline.end\n";
        let p = Profile::parse_simpack("nan.prw", text).unwrap();
        assert_eq!(p.y_m.len(), 4);
        assert_eq!(
            p.warnings,
            vec!["nan.prw: 1 non-finite (NaN or infinite) points dropped".to_string()]
        );
    }
}
