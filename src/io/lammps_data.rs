//! LAMMPS data files, atom style atomic, with a Velocities section: the initial
//! state of a run, read exactly (17 significant digits round-trip every f64).

use crate::Vec2;
use crate::io::MAX_N;
use crate::physics::law::AtomStyle;
use crate::physics::state::State;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("{file}: cannot read: {source}")]
    Io { file: PathBuf, source: std::io::Error },
    #[error("{file}:{line}: {message}")]
    Bad { file: PathBuf, line: usize, message: String },
}

/// A data file's contents: the state and the box it declares.
#[derive(Debug, Clone, PartialEq)]
pub struct Data {
    pub state: State,
    pub xlo_xhi: (f64, f64),
    pub ylo_yhi: (f64, f64),
}

pub fn read(path: &Path) -> Result<Data, DataError> {
    let text = super::read_bounded(path, super::MAX_DATA_FILE)
        .map_err(|source| DataError::Io { file: path.to_path_buf(), source })?;
    parse(path, &text)
}

pub fn parse(path: &Path, text: &str) -> Result<Data, DataError> {
    let bad = |line: usize, message: String| DataError::Bad { file: path.to_path_buf(), line, message };
    let lines: Vec<(usize, &str)> = text.lines().enumerate().map(|(i, l)| (i + 1, l)).collect();
    let strip = |l: &str| l.split('#').next().unwrap_or("").trim().to_string();
    let num = |line: usize, s: &str, what: &str| -> Result<f64, DataError> {
        let v: f64 = s.parse().map_err(|_| bad(line, format!("{what} `{s}` is not a number")))?;
        if v.is_finite() { Ok(v) } else { Err(bad(line, format!("{what} `{s}` is not finite"))) }
    };
    let mut atoms: Option<usize> = None;
    let mut xb = None;
    let mut yb = None;
    // Header: up to the first section keyword. The first line is a title.
    let mut at = 1;
    while at < lines.len() {
        let (ln, raw) = lines[at];
        let l = strip(raw);
        if l.is_empty() {
            at += 1;
            continue;
        }
        let w: Vec<&str> = l.split_whitespace().collect();
        if w.len() == 2 && w[1] == "atoms" {
            let count: u64 =
                w[0].parse().map_err(|_| bad(ln, format!("atom count `{}` is not a whole number", w[0])))?;
            if count == 0 || count > MAX_N {
                return Err(bad(ln, format!("atom count {count} is outside 1..={MAX_N}")));
            }
            atoms = Some(count as usize);
        } else if w.len() == 3 && w[1] == "atom" && w[2] == "types" {
            if w[0] != "1" {
                return Err(bad(ln, format!("{} atom types: vibrobed beds have exactly one", w[0])));
            }
        } else if w.len() == 4 && w[2] == "xlo" {
            xb = Some((num(ln, w[0], "xlo")?, num(ln, w[1], "xhi")?));
        } else if w.len() == 4 && w[2] == "ylo" {
            yb = Some((num(ln, w[0], "ylo")?, num(ln, w[1], "yhi")?));
        } else if (w.len() == 4 && w[2] == "zlo") || w.last() == Some(&"yz") {
        } else if w[0].chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
            break;
        } else {
            return Err(bad(ln, format!("unexpected header line `{l}`")));
        }
        at += 1;
    }
    let n = atoms.ok_or_else(|| bad(at, "no `N atoms` line in the header".into()))?;
    let (xlo, xhi) = xb.ok_or_else(|| bad(at, "no `xlo xhi` line in the header".into()))?;
    let (ylo, yhi) = yb.ok_or_else(|| bad(at, "no `ylo yhi` line in the header".into()))?;

    let mut x: Vec<Option<Vec2>> = vec![None; n];
    let mut v: Vec<Option<Vec2>> = vec![None; n];
    let mut seen_atoms = false;
    // Sections: a keyword line, a blank line, then the section's lines.
    while at < lines.len() {
        let (ln, raw) = lines[at];
        let keyword = strip(raw);
        at += 1;
        if keyword.is_empty() {
            continue;
        }
        let style = raw.split_once('#').map(|(_, c)| c.trim()).unwrap_or("");
        if keyword.starts_with(|c: char| c.is_ascii_digit() || c == '-') {
            return Err(bad(
                ln,
                format!(
                    "line `{keyword}` is outside any section: a section has more lines than the header's {n} \
                     atoms, or a section keyword is missing"
                ),
            ));
        }
        let rows = match keyword.as_str() {
            "Masses" => 1,
            "Atoms" | "Velocities" => n,
            _ => {
                return Err(bad(
                    ln,
                    format!("section `{keyword}` is not supported (expected Masses, Atoms, Velocities)"),
                ));
            }
        };
        if keyword == "Atoms" && !style.is_empty() && style != "atomic" {
            return Err(bad(ln, format!("atom style `{style}`: only atom style atomic is read")));
        }
        let mut got = 0;
        while got < rows {
            let Some(&(ln, raw)) = lines.get(at) else {
                return Err(bad(lines.len(), format!("section {keyword} ends after {got} of {rows} lines")));
            };
            at += 1;
            let l = strip(raw);
            if l.is_empty() {
                if got == 0 {
                    continue;
                }
                return Err(bad(ln, format!("section {keyword} has {got} lines; the header says {rows}")));
            }
            let w: Vec<&str> = l.split_whitespace().collect();
            let id = |s: &str| -> Result<usize, DataError> {
                let id: usize =
                    s.parse().map_err(|_| bad(ln, format!("atom id `{s}` is not a whole number")))?;
                if id == 0 || id > n {
                    return Err(bad(ln, format!("atom id {id} is outside 1..={n} (ids must be 1..N)")));
                }
                Ok(id - 1)
            };
            match keyword.as_str() {
                "Masses" => {
                    if w.len() != 2 || num(ln, w[1], "mass")? != 1.0 {
                        return Err(bad(ln, format!("mass line `{l}`: the bed's unit mass is 1")));
                    }
                }
                "Atoms" => {
                    if w.len() != 5 && w.len() != 8 {
                        return Err(bad(
                            ln,
                            format!(
                                "atom line has {} columns; atom style atomic has 5 (id type x y z) or 8 \
                                 (with image flags)",
                                w.len()
                            ),
                        ));
                    }
                    let i = id(w[0])?;
                    if w[1] != "1" {
                        return Err(bad(
                            ln,
                            format!(
                                "atom {} has type `{}`: vibrobed beds have one atom type, 1",
                                i + 1,
                                w[1]
                            ),
                        ));
                    }
                    if x[i].is_some() {
                        return Err(bad(ln, format!("atom id {} appears twice", i + 1)));
                    }
                    let mut p = Vec2::new(num(ln, w[2], "x")?, num(ln, w[3], "y")?);
                    if w.len() == 8 {
                        let image = |s: &str| {
                            s.parse::<i64>()
                                .map_err(|_| bad(ln, format!("image flag `{s}` is not an integer")))
                        };
                        p.x += image(w[5])? as f64 * (xhi - xlo);
                        p.y += image(w[6])? as f64 * (yhi - ylo);
                    }
                    x[i] = Some(p);
                }
                _ => {
                    if w.len() != 4 {
                        return Err(bad(
                            ln,
                            format!("velocity line has {} columns; expected 4 (id vx vy vz)", w.len()),
                        ));
                    }
                    let i = id(w[0])?;
                    if v[i].is_some() {
                        return Err(bad(ln, format!("velocity of atom {} appears twice", i + 1)));
                    }
                    v[i] = Some(Vec2::new(num(ln, w[1], "vx")?, num(ln, w[2], "vy")?));
                }
            }
            got += 1;
        }
        seen_atoms |= keyword == "Atoms";
    }
    if !seen_atoms {
        return Err(bad(lines.len(), "no Atoms section".into()));
    }
    let x: Vec<Vec2> = x.into_iter().map(|p| p.expect("every id seen once in a full section")).collect();
    let v = match v.iter().position(Option::is_none) {
        Some(0) if v.iter().all(Option::is_none) => {
            return Err(bad(lines.len(), "no Velocities section: the initial state needs velocities".into()));
        }
        Some(i) => return Err(bad(lines.len(), format!("no velocity for atom {}", i + 1))),
        None => v.into_iter().map(Option::unwrap).collect(),
    };
    Ok(Data { state: State { id: (1..=n as u64).collect(), x, v }, xlo_xhi: (xlo, xhi), ylo_yhi: (ylo, yhi) })
}

/// Render a state as a data file (atom style atomic, z = 0, unit mass), ids in
/// the order given, every number to 17 significant digits.
pub fn render(state: &State, xlo_xhi: (f64, f64), ylo_yhi: (f64, f64), title: &str) -> String {
    render_style(state, xlo_xhi, ylo_yhi, title, AtomStyle::Atomic)
}

/// As [`render`], in the given atom style: `Sphere` writes discs of diameter d
/// and density 1 (decks then set the mass to 1) and zero angular velocities.
pub fn render_style(
    state: &State,
    xlo_xhi: (f64, f64),
    ylo_yhi: (f64, f64),
    title: &str,
    style: AtomStyle,
) -> String {
    let mut s = String::with_capacity(120 * state.x.len() + 400);
    let _ = writeln!(s, "LAMMPS data file: {title}\n\n{} atoms\n1 atom types\n", state.x.len());
    let _ = writeln!(
        s,
        "{:.16e} {:.16e} xlo xhi\n{:.16e} {:.16e} ylo yhi\n-0.5 0.5 zlo zhi\n",
        xlo_xhi.0, xlo_xhi.1, ylo_yhi.0, ylo_yhi.1
    );
    match style {
        AtomStyle::Atomic => {
            let _ = writeln!(s, "Masses\n\n1 1\n\nAtoms # atomic\n");
        }
        AtomStyle::Sphere => {
            let _ = writeln!(s, "Atoms # sphere\n");
        }
    }
    for (id, p) in state.id.iter().zip(&state.x) {
        let disc = if style == AtomStyle::Sphere { "1 1 " } else { "" };
        let _ = writeln!(s, "{id} 1 {disc}{:.16e} {:.16e} 0", p.x, p.y);
    }
    let _ = writeln!(s, "\nVelocities\n");
    for (id, v) in state.id.iter().zip(&state.v) {
        let spin = if style == AtomStyle::Sphere { " 0 0 0" } else { "" };
        let _ = writeln!(s, "{id} {:.16e} {:.16e} 0{spin}", v.x, v.y);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> State {
        State {
            id: vec![1, 2, 3],
            x: vec![Vec2::new(0.1, 1.0 / 3.0), Vec2::new(5.0, 2.0_f64.sqrt()), Vec2::new(9.9, 1e-300)],
            v: vec![Vec2::new(-1.0 / 7.0, 0.0), Vec2::new(3.0, -4.5), Vec2::new(std::f64::consts::PI, 1e10)],
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let s = state();
        let text = render(&s, (0.0, 10.0), (-2.0, 20.0), "test");
        let d = parse(Path::new("t.data"), &text).unwrap();
        assert_eq!(d.state, s);
        assert_eq!((d.xlo_xhi, d.ylo_yhi), ((0.0, 10.0), (-2.0, 20.0)));
    }

    #[test]
    fn image_flags_and_any_order_are_read() {
        let text = "title\n\n2 atoms\n1 atom types\n0 10 xlo xhi\n0 5 ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # \
         atomic\n\n2 1 1.5 2.0 0.0 1 0 0\n1 1 3.0 4.0 0.0 0 0 0\n\nVelocities\n\n1 0.5 0.25 0\n2 -1 -2 0\n";
        let d = parse(Path::new("t.data"), text).unwrap();
        assert_eq!(d.state.x, vec![Vec2::new(3.0, 4.0), Vec2::new(11.5, 2.0)]);
        assert_eq!(d.state.v[1], Vec2::new(-1.0, -2.0));
    }

    #[test]
    fn broken_files_name_the_line() {
        let good = render(&state(), (0.0, 10.0), (0.0, 20.0), "t");
        let cases = [
            (good.replace("3 atoms", "4 atoms"), "section Atoms"),
            (good.replace("3 atoms", "1000000000000 atoms"), "outside"),
            (good.replace("2 1 5.0000000000000000e0", "2 1 five"), "not a number"),
            (good.replace("\nVelocities\n", "\n"), "outside any section"),
            (good.replace("Atoms # atomic", "Atoms # sphere"), "atom style"),
            (good.replace("3 1 9.9", "2 1 9.9"), "twice"),
            (good.replace("1 1\n\nAtoms", "1 2.5\n\nAtoms"), "unit mass"),
        ];
        for (text, says) in cases {
            let e = parse(Path::new("bad.data"), &text).unwrap_err().to_string();
            assert!(e.starts_with("bad.data:") && e.contains(says), "{says}: {e}");
        }
    }
}
