//! `cl1 run` writes the paper's comparison figure: three panels side by side with one legend
//! row beneath them — (a) ccm, (b) cl1, (c) cl1_gp at the largest N on the forest (Fig. 4);
//! cl1 and cl1_gp at N = 25 and 100 with their BIT* search trees in the bug trap (Fig. 5).

mod common;

use std::path::Path;

use common::run_ok;

/// Runs `cl1 run WORLD --runs RUNS` into `out` and asserts exit 0.
fn run(world: &str, runs: &str, out: &Path) {
    run_ok(&[world, "--runs", runs], out);
}

/// How many lines of `svg` are exactly `text` (the SVG backend writes every text on a line
/// of its own).
fn lines(svg: &str, text: &str) -> usize {
    svg.lines().filter(|l| *l == text).count()
}

/// The width and height of a PNG file (its IHDR chunk).
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn the_forest_run_writes_three_comparison_panels_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("forest");
    run("worlds/dubins_forest.toml", "2", &out);
    let png = std::fs::read(out.join("comparison.png")).unwrap();
    assert!(png.len() > 20_000, "comparison.png has {} bytes", png.len());
    // Three 900-pixel panels; the 16 m × 8 m forest at equal scales on both axes makes each
    // about half as tall as wide, plus the titles, the axes and the legend row.
    let (w, h) = png_size(&png);
    assert_eq!(w, 3 * 900);
    assert!((550..=750).contains(&h), "height {h}");
    let svg = std::fs::read_to_string(out.join("comparison.svg")).unwrap();
    assert!(svg.len() > 20_000, "comparison.svg has {} bytes", svg.len());
    for text in [
        "(a) CCM",
        "(b) CL1 (prior)",
        "(c) CL1-GP, N = 100",
        "2/2 reached the goal",
        "tube",
        "runs",
        "plan",
        "goal region",
        "start",
    ] {
        assert!(svg.contains(text), "comparison.svg lacks `{text}`");
    }
    // One legend for all panels: each entry once.
    assert_eq!(lines(&svg, "goal region"), 1);
    // Every panel made it into the SVG (its file is written when the picture is presented).
    assert_eq!(lines(&svg, "x [m]"), 3);
    // The per-mode figure stays, with a legend in each of its five panels.
    let tracks = std::fs::read_to_string(out.join("tracks.svg")).unwrap();
    assert_eq!(lines(&tracks, "goal region"), 5);
}

#[test]
fn the_bug_trap_comparison_shows_the_three_search_trees_of_fig5() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("trap");
    run("worlds/quadrotor_bugtrap.toml", "1", &out);
    let (w, h) = png_size(&std::fs::read(out.join("comparison.png")).unwrap());
    // The 8 m × 6 m world: each panel about three quarters as tall as wide.
    assert_eq!(w, 3 * 900);
    assert!((750..=950).contains(&h), "height {h}");
    let svg = std::fs::read_to_string(out.join("comparison.svg")).unwrap();
    for title in [
        "(a) CL1 (prior)",
        "(b) CL1-GP, N = 25",
        "(c) CL1-GP, N = 100",
    ] {
        assert_eq!(lines(&svg, title), 1, "comparison.svg lacks `{title}`");
    }
    assert!(!svg.contains("(a) CCM"));
    assert_eq!(lines(&svg, "search tree"), 1);
    assert_eq!(lines(&svg, "x [m]"), 3);
}
