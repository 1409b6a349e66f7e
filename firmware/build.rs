//! The replayed measurements: from the CSVs of a `supertwist paper --precision both` folder
//! named by `SUPERTWIST_REPLAY` (as CI makes it), the first `SAMPLES` samples of joint 1's STA
//! and joint 2's RBF-STA, as little-endian `[r, theta, theta_dot, phi]` per sample: f64 for the
//! f64 controllers' runs, and for their f32 twins' runs each value rounded to f32, as the
//! host's f32 controller read it.

use std::path::PathBuf;

const SAMPLES: usize = 6000;

fn main() {
    println!("cargo:rerun-if-env-changed=SUPERTWIST_REPLAY");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    std::fs::copy("memory.x", out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    let dir = PathBuf::from(
        std::env::var("SUPERTWIST_REPLAY")
            .expect("SUPERTWIST_REPLAY names a `supertwist paper --precision both` folder"),
    );
    for (name, single) in [
        ("joint1_sta", false),
        ("joint2_rbf-sta", false),
        ("joint1_sta-f32", true),
        ("joint2_rbf-sta-f32", true),
    ] {
        let csv = dir.join(format!("{name}.csv"));
        println!("cargo:rerun-if-changed={}", csv.display());
        let text =
            std::fs::read_to_string(&csv).unwrap_or_else(|e| panic!("{}: {e}", csv.display()));
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
        let cols = [
            col("reference"),
            col("theta_measured"),
            col("theta_dot_measured"),
            col("phi_measured"),
        ];
        let mut bytes = Vec::with_capacity(SAMPLES * 32);
        for line in lines.take(SAMPLES) {
            let fields: Vec<&str> = line.split(',').collect();
            for c in cols {
                let v: f64 = fields[c].parse().unwrap();
                if single {
                    bytes.extend_from_slice(&(v as f32).to_le_bytes());
                } else {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        std::fs::write(out.join(format!("{name}.bin")), bytes).unwrap();
    }
}
