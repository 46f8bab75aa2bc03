//! What the engines print: the thermo block of a log and the run loop's timing.

use anyhow::{Context, bail};

/// The engine's own timing of its run loop: "Loop time of T on P procs for S steps".
pub fn loop_time(log: &str) -> Option<f64> {
    log.lines().find_map(|l| l.strip_prefix("Loop time of ")?.split_whitespace().next()?.parse().ok())
}

/// Rows of a thermo block in an engine log: step, t, vcm_x, vcm_y (and the rest).
#[derive(Debug, Clone, PartialEq)]
pub struct ThermoLog {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl ThermoLog {
    /// A column by name; `v_x` also finds `x` (LIGGGHTS drops the prefix of variables).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let bare = name.strip_prefix("v_").unwrap_or(name);
        let c = self.columns.iter().position(|h| h == name || h == bare)?;
        Some(self.rows.iter().map(|r| r[c]).collect())
    }
}

/// Parse the thermo block of a LAMMPS or LIGGGHTS log (the one after `run`).
pub fn parse_log(text: &str) -> anyhow::Result<ThermoLog> {
    let mut lines = text.lines();
    let header = lines
        .by_ref()
        .find(|l| l.trim_start().starts_with("Step "))
        .context("no thermo header (a line starting with `Step`) in the log")?;
    let columns: Vec<String> = header.split_whitespace().map(str::to_string).collect();
    let mut rows = Vec::new();
    for l in lines {
        let w: Vec<&str> = l.split_whitespace().collect();
        if w.len() != columns.len() {
            break;
        }
        match w.iter().map(|x| x.parse::<f64>()).collect::<Result<Vec<f64>, _>>() {
            Ok(r) => rows.push(r),
            Err(_) => break,
        }
    }
    if rows.is_empty() {
        bail!("the thermo block after `{}` has no rows", header.trim());
    }
    Ok(ThermoLog { columns, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_thermo_block() {
        let log = "LAMMPS\nStep v_t v_vcmx v_vcmy KinEng PotEng \n0 0 1.5 -2 3 4\n25 0.01 1.25 -2.5 3 \
         4\nLoop time of 0.1\n";
        let t = parse_log(log).unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.column("v_vcmy").unwrap(), vec![-2.0, -2.5]);
    }
}
