//! `transfer-bench video` on a checkpoint trained here: a real GIF (decoded back) whose
//! frames are pictures that move, side by side with other physics; an MP4 through ffmpeg;
//! clear errors before anything is written. Needs Debian's libosmesa6 (and ffmpeg for the
//! MP4): with `CI` set a missing one is a failure, else its part is skipped.

mod common;

use std::path::Path;

use common::{bin, tmp_dir};

fn ci() -> bool {
    std::env::var_os("CI").is_some()
}

/// A tiny TD3 on InvertedPendulum, trained into `dir/ip`.
fn trained(dir: &Path) -> std::path::PathBuf {
    let out = dir.join("ip");
    let args = ["train", "--env", "InvertedPendulum-v5", "--algo", "td3", "--steps", "300"];
    let sets = ["--set", "hidden=[16, 16]", "--set", "start_steps=100", "--quiet", "--out"];
    let o = bin().args(args).args(sets).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// Every frame of a GIF as RGBA, with its size.
fn decode_gif(path: &Path) -> (u16, u16, Vec<Vec<u8>>) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let (w, h) = (dec.width(), dec.height());
    let mut frames = vec![];
    while let Some(f) = dec.read_next_frame().unwrap() {
        assert_eq!((f.width, f.height), (w, h), "whole frames");
        frames.push(f.buffer.to_vec());
    }
    (w, h, frames)
}

fn colours(rgba: &[u8]) -> usize {
    let mut c: Vec<&[u8]> = rgba.chunks_exact(4).collect();
    c.sort_unstable();
    c.dedup();
    c.len()
}

/// The left and right halves of an RGBA frame `w` wide differ somewhere.
fn halves_differ(rgba: &[u8], w: usize) -> bool {
    rgba.chunks_exact(4 * w).any(|row| row[..2 * w] != row[2 * w..])
}

#[test]
fn a_checkpoint_becomes_a_clip_that_moves_beside_other_physics() {
    let dir = tmp_dir("video", "gif");
    let ckpt = trained(&dir);
    let gif = dir.join("clip.gif");
    let o = bin()
        .arg("video")
        .arg(&ckpt)
        .args(["--beside", "pole.mass*=4", "--width", "64", "--height", "48", "--seconds", "2"])
        .args(["--episodes", "40"])
        .arg("--out")
        .arg(&gif)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    if !ci() && err.contains("apt-get install libosmesa6") {
        eprintln!("skipped: {err}");
        return;
    }
    assert!(o.status.success(), "{err}");
    let text = String::from_utf8_lossy(&o.stdout);
    // InvertedPendulum's dt is 0.04 s: a frame per step at 25 fps, 2 s = 50 frames.
    assert!(text.contains("50 frames, 2.0 s at 25.0 fps"), "{text}");
    assert!(text.contains("InvertedPendulum-v5[pole.mass*=4]"), "{text}");
    let (w, h, frames) = decode_gif(&gif);
    assert_eq!((w, h, frames.len()), (128, 48, 50), "two 64x48 panels side by side");
    for (i, f) in frames.iter().enumerate() {
        assert!(colours(f) > 10, "frame {i} is blank: {} colours", colours(f));
    }
    let changed = frames.windows(2).filter(|p| p[0] != p[1]).count();
    assert!(changed > 10, "only {changed} of 49 frame pairs differ");
    assert!(frames.iter().any(|f| halves_differ(f, 64)), "the two physics look alike throughout");
    // The same command draws the same file.
    let again = dir.join("again.gif");
    let args = ["--beside", "pole.mass*=4", "--width", "64", "--height", "48", "--seconds", "2"];
    let args = [&args[..], &["--episodes", "40"]].concat();
    let o = bin().arg("video").arg(&ckpt).args(args).arg("--out").arg(&again).output().unwrap();
    assert!(o.status.success());
    assert_eq!(std::fs::read(&gif).unwrap(), std::fs::read(&again).unwrap());
}

#[test]
fn an_mp4_goes_through_ffmpeg() {
    let dir = tmp_dir("video", "mp4");
    let ckpt = trained(&dir);
    let mp4 = dir.join("clip.mp4");
    let args =
        ["--width", "64", "--height", "48", "--seconds", "1", "--no-captions", "--episodes", "40"];
    let o = bin().arg("video").arg(&ckpt).args(args).arg("--out").arg(&mp4).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    if !ci() && (err.contains("libosmesa6") || err.contains("needs ffmpeg")) {
        eprintln!("skipped: {err}");
        return;
    }
    assert!(o.status.success(), "{err}");
    let probe = std::process::Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries"])
        .args(["stream=width,height,nb_read_frames,codec_name", "-of", "csv=p=0"])
        .arg(&mp4)
        .output()
        .unwrap();
    let info = String::from_utf8_lossy(&probe.stdout);
    assert_eq!(info.trim(), "h264,64,48,25", "{info}");
}

#[test]
fn bad_requests_fail_before_anything_is_written() {
    let dir = tmp_dir("video", "errors");
    let ckpt = trained(&dir);
    let run = |args: &[&str], out: &str| {
        let o = bin().arg("video").arg(&ckpt).args(args).arg("--out").arg(dir.join(out)).output();
        let o = o.unwrap();
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(!dir.join(out).exists(), "{out} written");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let err = run(&[], "clip.avi");
    assert!(err.contains("clip.avi: a clip is written as .gif or .mp4"), "{err}");
    let err = run(&["--beside", "pole.weight*=2"], "c.gif");
    assert!(err.contains("pole.weight") && err.contains("valid parameters"), "{err}");
    let err = run(&["--env", "Hopper-v5"], "c.gif");
    assert!(err.contains("acts on observations of 4 and 1 action(s)"), "{err}");
    if !err.contains("libosmesa6") {
        let err = run(&["--width", "4000"], "c.gif");
        assert!(err.contains("4000x480 frame is larger than") && err.contains("640x480"), "{err}");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "temp files left: {leftovers:?}");
}

const CLIPS_SPEC: &str = r#"
name = "clips"
algorithms = ["td3"]
seeds = 2

[[experiment]]
name = "pole_mass"
kind = "dynamics_change"
env = "InvertedPendulum-v5"
changes = ["pole.mass*=4"]
pre_steps = 600
post_steps = 300
transfer = "l1,l2"

[agent]
hidden = [16, 16]
start_steps = 100

[loop]
eval_every = 300
eval_episodes = 1

[report]
videos = true
video_seconds = 1
video_size = 48
"#;

#[test]
fn the_report_shows_each_runs_policies_before_and_after_the_change() {
    let dir = tmp_dir("video", "report");
    let spec = dir.join("clips.toml");
    std::fs::write(&spec, CLIPS_SPEC).unwrap();
    let out = dir.join("r");
    let o = bin().arg("run").arg(&spec).arg("--out").arg(&out).arg("--quiet").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    if !ci() && report.contains("libosmesa6") {
        eprintln!("skipped: no OSMesa");
        return;
    }
    // One clip per condition and algorithm: the lowest seed's, three panels of 48x48.
    assert!(err.contains("clips: 1 drawn, 0 unchanged, 0 runs without one"), "{err}");
    let gif = "plots/clips/pole_mass.pole.mass_x4.td3.s0.gif";
    let (w, h, frames) = decode_gif(&out.join(gif));
    assert_eq!((w, h), (144, 48));
    assert!(!frames.is_empty() && frames.len() <= 25, "{} frames in 1 s", frames.len());
    assert!(report.contains(&format!("![pole_mass.pole.mass_x4.td3.s0]({gif})")), "{report}");
    assert!(report.contains("before the change (pre's final policy on InvertedPendulum-v5: return"));
    assert!(report.contains(
        "the change, no training (pre's final policy on InvertedPendulum-v5[pole.mass*=4]"
    ));
    assert!(report
        .contains("after the transfer (post's final policy on InvertedPendulum-v5[pole.mass*=4]"));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains(&format!("<img src=\"{gif}\"")), "the HTML report embeds it");
    // Unchanged checkpoints: the clip is kept, not drawn again.
    let o = bin().arg("report").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("clips: 0 drawn, 1 unchanged"), "{err}");
    // A folder kept without checkpoints (as reproduction/ is) says so instead.
    for e in std::fs::read_dir(out.join("nodes")).unwrap() {
        let _ = std::fs::remove_dir_all(e.unwrap().path().join("checkpoint"));
    }
    let o = bin().arg("report").arg(&out).output().unwrap();
    assert!(o.status.success());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report
            .contains("No clip of pole_mass.pole.mass_x4.td3.s0: its folder keeps no checkpoints"),
        "{report}"
    );
}
