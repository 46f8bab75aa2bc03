//! LAMMPS text dumps (`ITEM: ATOMS id x y vx vy`), the format OVITO opens. The
//! writer gives each number's shortest digits that read back to the same bits;
//! the reader takes any column order, so it reads the reference engines' dumps
//! as well as ours.

use crate::Vec2;
use crate::io::MAX_N;
use crate::physics::state::Snapshot;
use std::fmt::Write as _;
use std::path::Path;

/// Append one frame to `out`. `y_range` is written as the y box bounds.
pub fn render(out: &mut String, frame: &Snapshot, width: f64, y_range: (f64, f64)) {
    let _ = write!(out, "ITEM: TIMESTEP\n{}\n", frame.step);
    if let Some(t) = frame.time {
        let _ = write!(out, "ITEM: TIME\n{t:.16e}\n");
    }
    let _ = write!(out, "ITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff pp\n", frame.id.len());
    let _ = write!(
        out,
        "0 {width:.16e}\n{:.16e} {:.16e}\n-0.5 0.5\nITEM: ATOMS id x y vx vy\n",
        y_range.0, y_range.1
    );
    // Ryu, not `{:.16e}`: a run's snapshots are written while it steps, and
    // formatting took ~230 ns a number, 1.4 ms a frame of the Fig. 1 bed.
    let mut digits = ryu::Buffer::new();
    for ((id, x), v) in frame.id.iter().zip(&frame.x).zip(&frame.v) {
        let _ = write!(out, "{id}");
        for value in [x.x, x.y, v.x, v.y] {
            out.push(' ');
            out.push_str(digits.format(value));
        }
        out.push('\n');
    }
}

#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct DumpError {
    pub file: String,
    pub line: usize,
    pub message: String,
}

pub fn read(path: &Path) -> Result<Vec<Snapshot>, DumpError> {
    let text = std::fs::read_to_string(path).map_err(|e| DumpError {
        file: path.display().to_string(),
        line: 0,
        message: e.to_string(),
    })?;
    parse(&path.display().to_string(), &text)
}

pub fn parse(file: &str, text: &str) -> Result<Vec<Snapshot>, DumpError> {
    let bad = |line: usize, message: String| DumpError { file: file.to_string(), line, message };
    let lines: Vec<&str> = text.lines().collect();
    let mut frames = Vec::new();
    let mut at = 0;
    let (mut step, mut time, mut count) = (None, None, None);
    let value = |at: usize| {
        lines.get(at + 1).map(|l| l.trim()).ok_or_else(|| bad(at + 1, "file ends after an ITEM line".into()))
    };
    while at < lines.len() {
        let l = lines[at].trim();
        if l.is_empty() {
            at += 1;
            continue;
        }
        let item = l
            .strip_prefix("ITEM: ")
            .ok_or_else(|| bad(at + 1, format!("expected an ITEM line, got `{l}`")))?;
        if item == "TIMESTEP" {
            step = Some(
                value(at)?
                    .parse::<u64>()
                    .map_err(|_| bad(at + 2, "timestep is not a whole number".into()))?,
            );
            at += 2;
        } else if item == "TIME" {
            time = Some(value(at)?.parse::<f64>().map_err(|_| bad(at + 2, "time is not a number".into()))?);
            at += 2;
        } else if item == "NUMBER OF ATOMS" {
            let n = value(at)?
                .parse::<u64>()
                .map_err(|_| bad(at + 2, "atom count is not a whole number".into()))?;
            if n > MAX_N {
                return Err(bad(at + 2, format!("atom count {n} is beyond {}", MAX_N)));
            }
            count = Some(n as usize);
            at += 2;
        } else if item.starts_with("BOX BOUNDS") {
            at += 4;
        } else if let Some(cols) = item.strip_prefix("ATOMS ") {
            let cols: Vec<&str> = cols.split_whitespace().collect();
            let col = |name: &str| {
                cols.iter().position(|c| *c == name).ok_or_else(|| bad(at + 1, format!("no `{name}` column")))
            };
            let (ci, cx, cy, cvx, cvy) = (col("id")?, col("x")?, col("y")?, col("vx")?, col("vy")?);
            let n = count.ok_or_else(|| bad(at + 1, "ATOMS before NUMBER OF ATOMS".into()))?;
            let mut rows = Vec::with_capacity(n);
            for k in 0..n {
                let ln = at + 1 + k;
                let w: Vec<&str> = lines
                    .get(ln)
                    .ok_or_else(|| bad(ln, format!("frame ends after {k} of {n} atoms")))?
                    .split_whitespace()
                    .collect();
                if w.len() < cols.len() {
                    return Err(bad(ln + 1, format!("{} columns, the header names {}", w.len(), cols.len())));
                }
                let f = |c: usize| {
                    w[c].parse::<f64>().map_err(|_| bad(ln + 1, format!("`{}` is not a number", w[c])))
                };
                let id = w[ci]
                    .parse::<u64>()
                    .map_err(|_| bad(ln + 1, format!("id `{}` is not a whole number", w[ci])))?;
                rows.push((id, Vec2::new(f(cx)?, f(cy)?), Vec2::new(f(cvx)?, f(cvy)?)));
            }
            rows.sort_by_key(|r| r.0);
            frames.push(Snapshot {
                step: step.ok_or_else(|| bad(at + 1, "ATOMS before TIMESTEP".into()))?,
                time: time.take(),
                id: rows.iter().map(|r| r.0).collect(),
                x: rows.iter().map(|r| r.1).collect(),
                v: rows.iter().map(|r| r.2).collect(),
            });
            at += 1 + n;
        } else {
            return Err(bad(at + 1, format!("unknown item `{item}`")));
        }
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let f = Snapshot {
            step: 2500,
            time: Some(1.0),
            id: vec![1, 2],
            x: vec![Vec2::new(1.0 / 3.0, 2.0), Vec2::new(7.0, 1e-17)],
            v: vec![Vec2::new(-0.1, 0.2), Vec2::new(1e300, -5.5)],
        };
        let mut text = String::new();
        render(&mut text, &f, 10.0, (-1.2, 30.0));
        render(&mut text, &Snapshot { step: 2600, time: None, ..f.clone() }, 10.0, (-1.2, 30.0));
        let back = parse("t", &text).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0], f);
        assert_eq!((back[1].step, back[1].time), (2600, None));
    }

    #[test]
    fn reads_lammps_custom_dumps_in_any_column_order() {
        // As written by LAMMPS: `dump d all custom 100 f.dump id type vx vy x y z`, unsorted.
        let text = "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff pp\n0 10\n0 \
         10\n-0.5 0.5\nITEM: ATOMS id type vx vy x y z\n2 1 0.5 0.6 3 4 0\n1 1 -1 -2 1 2 0\n";
        let f = &parse("t", text).unwrap()[0];
        assert_eq!(f.id, vec![1, 2]);
        assert_eq!(f.x[1], Vec2::new(3.0, 4.0));
        assert_eq!(f.v[0], Vec2::new(-1.0, -2.0));
        assert!(parse("t", &text.replace("2 1 0.5", "2 1 x0.5")).unwrap_err().to_string().contains("t:10"));
    }
}
