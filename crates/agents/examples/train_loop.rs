//! Run training iterations on a synthetic buffer, for profiling:
//! `cargo run --release --example train_loop -- td3 paper 11 3 2000`
//! (algo `td3`|`ddpg`, preset `paper`|`head`, obs dim, act dim, iterations).

use std::time::Instant;
use tb_agents::rng::{seeded, standard_normal, uniform};
use tb_agents::{Agent, Ddpg, DdpgConfig, ReplayBuffer, Td3, Td3Config};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let get = |i: usize, d: &str| a.get(i).cloned().unwrap_or_else(|| d.to_string());
    let (algo, preset) = (get(0, "td3"), get(1, "paper"));
    let (obs, act, iters): (usize, usize, u64) = (
        get(2, "11").parse().unwrap(),
        get(3, "3").parse().unwrap(),
        get(4, "2000").parse().unwrap(),
    );
    let max = vec![1.0; act];
    let mut agent: Box<dyn Agent> = match (algo.as_str(), preset.as_str()) {
        ("td3", "paper") => Box::new(Td3::new(obs, &max, Td3Config::default(), 0).unwrap()),
        ("td3", _) => Box::new(Td3::new(obs, &max, Td3Config::sfujim_head(), 0).unwrap()),
        ("ddpg", "paper") => Box::new(Ddpg::new(obs, &max, DdpgConfig::default(), 0).unwrap()),
        _ => Box::new(Ddpg::new(obs, &max, DdpgConfig::sfujim_head(), 0).unwrap()),
    };
    let mut rng = seeded(0);
    let mut buf = ReplayBuffer::new(obs, act, None);
    for _ in 0..20_000 {
        let o: Vec<f64> = (0..obs).map(|_| standard_normal(&mut rng)).collect();
        let u: Vec<f64> = (0..act).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
        let n: Vec<f64> = o.iter().map(|x| 0.95 * x).collect();
        buf.add(&o, &u, -o[0].abs(), &n, false);
    }
    let t = Instant::now();
    let mut last = None;
    for _ in 0..iters {
        last = Some(agent.train(&buf).unwrap());
    }
    let s = t.elapsed().as_secs_f64();
    println!("{algo} {preset} obs {obs} act {act}: {iters} iterations in {s:.2} s = {:.0} it/s; last {last:?}", iters as f64 / s);
}
