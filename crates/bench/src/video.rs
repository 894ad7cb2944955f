//! Clips of a policy acting: deterministic episodes (as evaluations run them) drawn by
//! [`tb_envs::render`], one panel per env side by side (the same policy before and after a
//! dynamics change, say), written as a GIF (no other program needed) or an MP4 (through
//! `ffmpeg`). Clips play in real time: a frame every `k` env steps, `k * dt` close to `1 / fps`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use tb_agents::Agent;
use tb_envs::render::{Frame, Renderer};
use tb_envs::Env;

use crate::BenchError;

/// One policy in one env, and the caption over it.
pub struct Panel {
    /// The policy (acting without exploration noise).
    pub agent: Box<dyn Agent>,
    /// The env (a MuJoCo env: only those render).
    pub env: Box<dyn Env>,
    /// The caption's first line, e.g. `Hopper-v5 [foot.length*=0.5]`.
    pub label: String,
}

/// What a clip shows.
#[derive(Debug, Clone)]
pub struct ClipOptions {
    /// Episodes per panel, one after another.
    pub episodes: usize,
    /// Reset seed of each panel's first episode (the others continue its stream).
    pub seed: u64,
    /// Width of one panel in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Frames per second wanted (the actual rate is `1 / (k * dt)`, see [`frame_steps`]).
    pub fps: f64,
    /// Stop after this many seconds of the clip; `None` for whole episodes.
    pub max_seconds: Option<f64>,
    /// Draw the caption (label, episode, step, return).
    pub captions: bool,
}

impl Default for ClipOptions {
    fn default() -> Self {
        Self {
            episodes: 1,
            seed: 100,
            width: 480,
            height: 480,
            fps: 25.0,
            max_seconds: None,
            captions: true,
        }
    }
}

/// The file formats, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Animated GIF, looping (written here).
    Gif,
    /// H.264 MP4 (written by `ffmpeg`, which must be on PATH).
    Mp4,
}

impl Format {
    /// The format of `path` from its extension.
    pub fn of(path: &Path) -> Result<Self, BenchError> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("gif") => Ok(Self::Gif),
            Some("mp4") => Ok(Self::Mp4),
            _ => Err(BenchError::Invalid(format!(
                "{}: a clip is written as .gif or .mp4 (by its extension)",
                path.display()
            ))),
        }
    }
}

/// What was shown in each panel.
#[derive(Debug, Clone, PartialEq)]
pub struct PanelSummary {
    /// The panel's label.
    pub label: String,
    /// Each finished episode's return.
    pub returns: Vec<f64>,
    /// Each finished episode's length.
    pub lengths: Vec<u32>,
}

/// What [`record`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipSummary {
    /// Frames in the file.
    pub frames: usize,
    /// Seconds between frames as the file plays them (a GIF's are whole centiseconds).
    pub frame_seconds: f64,
    /// Per panel, in order.
    pub panels: Vec<PanelSummary>,
}

/// Env steps per frame for a wanted `fps`: at least 1, and at least 2 centiseconds of sim
/// time (GIF's delay unit; viewers slow shorter delays down to 10 cs).
pub fn frame_steps(dt: f64, fps: f64) -> usize {
    let k = (1.0 / (fps * dt)).round().max(1.0) as usize;
    let min = (0.02 / dt).ceil().max(1.0) as usize;
    k.max(min)
}

/// A panel's episode state while recording.
struct Playing {
    obs: Vec<f64>,
    episode: usize,
    step: u32,
    ret: f64,
    done: bool,
    last: Option<Frame>,
    summary: PanelSummary,
}

/// Records `opts.episodes` deterministic episodes of each panel's policy in its env into
/// `out` (written whole or not at all). Panels that finish first hold their last frame.
pub fn record(
    panels: &mut [Panel],
    opts: &ClipOptions,
    out: &Path,
) -> Result<ClipSummary, BenchError> {
    let format = Format::of(out)?;
    check(panels, opts)?;
    let period = frame_steps(panels[0].env.dt(), opts.fps) as f64 * panels[0].env.dt();
    let max_frames = opts.max_seconds.map(|t| ((t / period).ceil() as usize).max(1));
    let steps: Vec<usize> =
        panels.iter().map(|p| ((period / p.env.dt()).round() as usize).max(1)).collect();
    let mut renderers = Vec::with_capacity(panels.len());
    let mut playing = Vec::with_capacity(panels.len());
    for p in panels.iter_mut() {
        let obs = p.env.reset(Some(opts.seed))?;
        renderers.push(Renderer::new(p.env.as_mut(), opts.width, opts.height).map_err(render_err)?);
        let summary = PanelSummary { label: p.label.clone(), returns: vec![], lengths: vec![] };
        playing.push(Playing {
            obs,
            episode: 0,
            step: 0,
            ret: 0.0,
            done: false,
            last: None,
            summary,
        });
    }
    let (w, h) = (opts.width * panels.len() as u32, opts.height);
    let tmp = tb_util::fs::temp_beside(out);
    let mut writer = Writer::new(format, &tmp, w, h, period)?;
    let frame_seconds = writer.frame_seconds(period);
    let mut frames = 0;
    let result = (|| loop {
        for ((p, r), s) in panels.iter_mut().zip(&mut renderers).zip(&mut playing) {
            if !s.done || s.last.is_none() {
                let caption = caption(opts, s);
                s.last = Some(r.render_captioned(p.env.as_mut(), &caption).map_err(render_err)?);
            }
        }
        let tiles: Vec<&Frame> = playing.iter().filter_map(|s| s.last.as_ref()).collect();
        writer.push(&tile(&tiles))?;
        frames += 1;
        if max_frames.is_some_and(|m| frames >= m) {
            return Ok(());
        }
        for ((p, s), k) in panels.iter_mut().zip(&mut playing).zip(&steps) {
            advance(p.agent.as_mut(), p.env.as_mut(), s, *k, opts.episodes)?;
        }
        // Every panel has shown its last episode's last frame.
        if playing.iter().all(|s| s.done) {
            return Ok(());
        }
    })();
    let written = match result {
        Ok(()) => writer.finish(),
        Err(e) => {
            writer.abandon();
            Err(e)
        }
    };
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, out).map_err(|e| io_err(out, e))) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    let panels = playing.into_iter().map(|s| s.summary).collect();
    Ok(ClipSummary { frames, frame_seconds, panels })
}

/// A clip has panels, episodes and a frame rate, and each panel's policy fits its env.
fn check(panels: &[Panel], opts: &ClipOptions) -> Result<(), BenchError> {
    if panels.is_empty() || opts.episodes == 0 {
        return Err(BenchError::Invalid("a clip needs at least one panel and one episode".into()));
    }
    if !(opts.fps > 0.0 && opts.fps.is_finite()) {
        return Err(BenchError::Invalid(format!("fps {}: give a positive number", opts.fps)));
    }
    for p in panels {
        let (obs, act) = (p.env.observation_space().dim(), p.env.action_space().dim());
        let agent = &p.agent;
        if (obs, act) != (agent.obs_dim(), agent.max_action().len()) {
            return Err(BenchError::Invalid(format!(
                "the policy ({}) acts on observations of {} and {} action(s); {} has {obs} and {act}",
                agent.algorithm(),
                agent.obs_dim(),
                agent.max_action().len(),
                p.label
            )));
        }
    }
    Ok(())
}

fn caption(opts: &ClipOptions, s: &Playing) -> String {
    if !opts.captions {
        return String::new();
    }
    let episode = match opts.episodes {
        1 => String::new(),
        n => format!("episode {}/{n}  ", (s.episode + 1).min(n)),
    };
    format!("{}\n{episode}step {}  return {:.1}", s.summary.label, s.step, s.ret)
}

/// Steps a panel `k` times (fewer at an episode's end, where the next one starts).
fn advance(
    agent: &mut dyn Agent,
    env: &mut dyn Env,
    s: &mut Playing,
    k: usize,
    episodes: usize,
) -> Result<(), BenchError> {
    if s.done {
        return Ok(());
    }
    if s.step > 0 && s.summary.lengths.len() > s.episode {
        // The frame after an episode's last step was shown: start the next.
        s.episode += 1;
        if s.episode == episodes {
            s.done = true;
            return Ok(());
        }
        s.obs = env.reset(None)?;
        (s.step, s.ret) = (0, 0.0);
        return Ok(());
    }
    for _ in 0..k {
        let step = env.step(&agent.select_action(&s.obs))?;
        s.ret += step.reward;
        s.step += 1;
        s.obs = step.obs;
        if step.terminated || step.truncated {
            s.summary.returns.push(s.ret);
            s.summary.lengths.push(s.step);
            break;
        }
    }
    Ok(())
}

/// Frames of one height side by side.
pub fn tile(frames: &[&Frame]) -> Frame {
    let height = frames[0].height;
    let width: u32 = frames.iter().map(|f| f.width).sum();
    let mut rgb = Vec::with_capacity(3 * (width * height) as usize);
    for row in 0..height as usize {
        for f in frames {
            let stride = 3 * f.width as usize;
            rgb.extend_from_slice(&f.rgb[row * stride..(row + 1) * stride]);
        }
    }
    Frame { width, height, rgb }
}

fn render_err(e: tb_envs::render::RenderError) -> BenchError {
    BenchError::Invalid(e.to_string())
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> BenchError {
    BenchError::Io { path: path.to_path_buf(), message: e.to_string() }
}

/// Where frames go as they come.
enum Writer {
    Gif { encoder: gif::Encoder<std::io::BufWriter<std::fs::File>>, delay: u16, path: PathBuf },
    Mp4 { child: Child, path: PathBuf },
}

impl Writer {
    fn new(format: Format, path: &Path, w: u32, h: u32, period: f64) -> Result<Self, BenchError> {
        match format {
            Format::Gif => {
                let (w16, h16) = (u16::try_from(w), u16::try_from(h));
                let (Ok(w16), Ok(h16)) = (w16, h16) else {
                    return Err(BenchError::Invalid(format!(
                        "{w}x{h}: a GIF is at most 65535 wide"
                    )));
                };
                let file = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
                let mut encoder = gif::Encoder::new(std::io::BufWriter::new(file), w16, h16, &[])
                    .map_err(|e| io_err(path, e))?;
                encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| io_err(path, e))?;
                let delay = (period * 100.0).round().max(2.0) as u16;
                Ok(Self::Gif { encoder, delay, path: path.to_path_buf() })
            }
            Format::Mp4 => {
                let child = Command::new("ffmpeg")
                    .args(["-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24"])
                    .args(["-s", &format!("{w}x{h}"), "-framerate", &format!("{}", 1.0 / period)])
                    .args(["-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264"])
                    .args(["-pix_fmt", "yuv420p"])
                    .args(["-f", "mp4"])
                    .arg(path)
                    .stdin(Stdio::piped())
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .map_err(|e| {
                        BenchError::Invalid(format!(
                            "writing {} needs ffmpeg ({e}); install it (apt-get install ffmpeg) or write a .gif",
                            path.display()
                        ))
                    })?;
                Ok(Self::Mp4 { child, path: path.to_path_buf() })
            }
        }
    }

    fn push(&mut self, frame: &Frame) -> Result<(), BenchError> {
        match self {
            Self::Gif { encoder, delay, path } => {
                let mut f = gif::Frame::from_rgb_speed(
                    frame.width as u16,
                    frame.height as u16,
                    &frame.rgb,
                    10,
                );
                f.delay = *delay;
                encoder.write_frame(&f).map_err(|e| io_err(path, e))
            }
            Self::Mp4 { child, path } => {
                let stdin = child.stdin.as_mut().expect("piped");
                if let Err(e) = stdin.write_all(&frame.rgb) {
                    // ffmpeg ended early: its own words say why.
                    drop(child.stdin.take());
                    let mut err = String::new();
                    if let Some(mut s) = child.stderr.take() {
                        let _ = std::io::Read::read_to_string(&mut s, &mut err);
                    }
                    let _ = child.wait();
                    return Err(io_err(path, format!("ffmpeg: {e}: {}", err.trim())));
                }
                Ok(())
            }
        }
    }

    /// The seconds between frames the file will play: a GIF's delay is whole centiseconds.
    fn frame_seconds(&self, period: f64) -> f64 {
        match self {
            Self::Gif { delay, .. } => f64::from(*delay) / 100.0,
            Self::Mp4 { .. } => period,
        }
    }

    /// Stops writing after an error: ffmpeg is killed and waited for, so that it writes
    /// nothing after the temp file is removed.
    fn abandon(self) {
        if let Self::Mp4 { mut child, .. } = self {
            drop(child.stdin.take());
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    fn finish(self) -> Result<(), BenchError> {
        match self {
            Self::Gif { encoder, path, .. } => {
                let file = encoder.into_inner().map_err(|e| io_err(&path, e))?;
                let file = file.into_inner().map_err(|e| io_err(&path, e.error().to_string()))?;
                file.sync_all().map_err(|e| io_err(&path, e))
            }
            Self::Mp4 { mut child, path } => {
                drop(child.stdin.take());
                let out = child.wait_with_output().map_err(|e| io_err(&path, e))?;
                if out.status.success() {
                    Ok(())
                } else {
                    let err = String::from_utf8_lossy(&out.stderr);
                    Err(io_err(&path, format!("ffmpeg failed ({}): {}", out.status, err.trim())))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_come_in_real_time_and_never_faster_than_gif_allows() {
        assert_eq!(frame_steps(0.008, 25.0), 5); // Hopper: 0.04 s
        assert_eq!(frame_steps(0.04, 25.0), 1); // InvertedPendulum
        assert_eq!(frame_steps(0.05, 25.0), 1); // HalfCheetah: 20 fps, as fast as it runs
        assert_eq!(frame_steps(0.008, 1000.0), 3); // at least 2 cs
        assert_eq!(frame_steps(0.02, 10.0), 5);
    }

    #[test]
    fn tiles_sit_side_by_side_row_by_row() {
        let a = Frame { width: 1, height: 2, rgb: vec![1, 1, 1, 2, 2, 2] };
        let b = Frame { width: 2, height: 2, rgb: vec![3, 3, 3, 4, 4, 4, 5, 5, 5, 6, 6, 6] };
        let t = tile(&[&a, &b]);
        assert_eq!((t.width, t.height), (3, 2));
        assert_eq!(t.rgb, vec![1, 1, 1, 3, 3, 3, 4, 4, 4, 2, 2, 2, 5, 5, 5, 6, 6, 6]);
    }

    #[test]
    fn the_format_comes_from_the_extension() {
        assert_eq!(Format::of(Path::new("a/clip.GIF")).unwrap(), Format::Gif);
        assert_eq!(Format::of(Path::new("clip.mp4")).unwrap(), Format::Mp4);
        let err = Format::of(Path::new("clip.avi")).unwrap_err().to_string();
        assert!(err.contains("clip.avi") && err.contains(".gif or .mp4"), "{err}");
    }
}
