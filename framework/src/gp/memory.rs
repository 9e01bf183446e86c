//! The memory an exact GP needs, stated before any allocation.
//!
//! The Gram matrix of `N` points is `N × N` doubles, `8N²` bytes (80 GB at `N = 10⁵`). At the
//! peak of a likelihood evaluation ([`log_marginal_likelihood_with_gradient`]) four such
//! matrices are alive: `K`, the factor `L` of `K̃`, `K̃⁻¹` (then `W = ααᵀ − K̃⁻¹`) and `W ∘ K`;
//! conditioning with fixed hyperparameters holds one (the factor, built in place). Every
//! conditioned output keeps its factor. So `m` outputs need
//!
//! `bytes = 8N² (m + 4)` when the hyperparameters are fitted, `8N² (m + 1)` otherwise
//!
//! (the `+1`/`+4` cover the output being built). The default limit is half the machine's
//! physical memory (`MemTotal` of `/proc/meminfo`).
//!
//! [`log_marginal_likelihood_with_gradient`]: super::log_marginal_likelihood_with_gradient

use crate::error::{Error, Result};

/// Bytes of one `N × N` matrix of doubles (saturating).
pub fn gram_bytes(points: usize) -> u128 {
    8 * (points as u128) * (points as u128)
}

/// Peak bytes of `outputs` exact GP outputs on `points` points (see the module doc).
pub fn required_bytes(points: usize, outputs: usize, fit: bool) -> u128 {
    gram_bytes(points) * (outputs as u128 + if fit { 4 } else { 1 })
}

/// `MemTotal` from `/proc/meminfo`, in bytes (`None` where it cannot be read).
pub fn physical_memory() -> Option<u128> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_meminfo(&text)
}

fn parse_meminfo(text: &str) -> Option<u128> {
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let mut parts = line.split_whitespace().skip(1);
    let value: u128 = parts.next()?.parse().ok()?;
    match parts.next() {
        Some("kB") | None => Some(value * 1024),
        _ => None,
    }
}

/// The default limit: half of [`physical_memory`], or 4 GiB where it is unknown.
pub fn default_memory_limit() -> (u128, &'static str) {
    match physical_memory() {
        Some(total) => (total / 2, "half of MemTotal in /proc/meminfo"),
        None => (4 << 30, "4 GiB: /proc/meminfo could not be read"),
    }
}

/// A size such as `512M`, `8G`, `1.5T`, `500MB` or `1000000` (bytes). The suffixes `K`, `M`,
/// `G`, `T` and `KiB` … `TiB` are powers of 1024 (as in `ulimit` and `free`); `KB` … `TB` are
/// powers of 1000, the units [`format_bytes`] prints.
pub fn parse_memory_size(text: &str) -> Result<u128> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale: u128 = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 1,
        "K" | "KIB" => 1 << 10,
        "M" | "MIB" => 1 << 20,
        "G" | "GIB" => 1 << 30,
        "T" | "TIB" => 1 << 40,
        "KB" => 1_000,
        "MB" => 1_000_000,
        "GB" => 1_000_000_000,
        "TB" => 1_000_000_000_000,
        _ => 0,
    };
    match number.parse::<f64>() {
        Ok(v) if scale > 0 && v.is_finite() && v > 0.0 && v * (scale as f64) < 1e30 => {
            Ok((v * scale as f64) as u128)
        }
        _ => Err(Error::setting(
            "--max-memory",
            format!(
                "expected a positive size such as 512M or 8G (powers of 1024), 500MB (powers of 1000) or 1000000 (bytes), got `{}`",
                crate::input_error::elide(text)
            ),
        )),
    }
}

/// A size in bytes as `12.3 GB` (decimal units, for messages).
pub fn format_bytes(bytes: u128) -> String {
    let b = bytes as f64;
    match b {
        b if b >= 1e12 => format!("{:.1} TB", b / 1e12),
        b if b >= 1e9 => format!("{:.1} GB", b / 1e9),
        b if b >= 1e6 => format!("{:.1} MB", b / 1e6),
        _ => format!("{bytes} bytes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_the_requirement_grows_as_n_squared() {
        assert_eq!(parse_memory_size("8G").unwrap(), 8 << 30);
        assert_eq!(parse_memory_size("1.5k").unwrap(), 1536);
        assert_eq!(parse_memory_size("100").unwrap(), 100);
        assert_eq!(parse_memory_size("2 GiB").unwrap(), 2 << 30);
        // M is a mebibyte, MB a megabyte (the unit of the messages).
        assert_eq!(parse_memory_size("100M").unwrap(), 100 << 20);
        assert_eq!(parse_memory_size("100MB").unwrap(), 100_000_000);
        assert_eq!(
            format_bytes(parse_memory_size("100MB").unwrap()),
            "100.0 MB"
        );
        for bad in ["", "-1G", "0", "8Q", "G", "nan"] {
            assert!(parse_memory_size(bad).is_err(), "{bad}");
        }
        // 10⁵ points: one Gram matrix is 80 GB; fitting 2 outputs holds 6 of them.
        assert_eq!(gram_bytes(100_000), 80_000_000_000);
        assert_eq!(required_bytes(100_000, 2, true), 480_000_000_000);
        assert_eq!(required_bytes(100_000, 2, false), 240_000_000_000);
        assert_eq!(
            parse_meminfo("MemTotal:       24683588 kB\nMemFree: 1 kB\n"),
            Some(24683588 * 1024)
        );
        assert_eq!(parse_meminfo("nothing"), None);
    }
}
