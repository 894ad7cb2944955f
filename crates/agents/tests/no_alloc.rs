//! A training step allocates nothing of its own (checked with a counting global allocator);
//! only the `gemm` crate's per-call packing buffers remain, and those are freed in the call.

mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use tb_agents::nn::in_gemm;
use tb_agents::CommonConfig;
use tb_agents::{Agent, Ddpg, DdpgConfig, Td3, Td3Config};

struct Counting;
static OURS: AtomicUsize = AtomicUsize::new(0);
static GEMM: AtomicUsize = AtomicUsize::new(0);
static LIVE: AtomicUsize = AtomicUsize::new(0);

fn count(size: usize) {
    if in_gemm() { &GEMM } else { &OURS }.fetch_add(1, Ordering::SeqCst);
    LIVE.fetch_add(size, Ordering::SeqCst);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count(l.size());
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Ordering::SeqCst);
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count(n);
        LIVE.fetch_sub(l.size(), Ordering::SeqCst);
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// (allocations outside gemm, allocations inside gemm, change in live bytes) over 10 steps.
fn allocs(agent: &mut dyn Agent, buf: &tb_agents::ReplayBuffer) -> (usize, usize, isize) {
    for _ in 0..4 {
        agent.train(buf).unwrap(); // warm-up (gemm sets up its thread-local workspace once)
    }
    let (o, g, l) =
        (OURS.load(Ordering::SeqCst), GEMM.load(Ordering::SeqCst), LIVE.load(Ordering::SeqCst));
    for _ in 0..10 {
        agent.train(buf).unwrap();
    }
    let live = LIVE.load(Ordering::SeqCst) as isize - l as isize;
    (OURS.load(Ordering::SeqCst) - o, GEMM.load(Ordering::SeqCst) - g, live)
}

#[test]
fn train_steps_do_not_allocate() {
    let buf = common::synthetic_buffer(11, 3, 300, 0);
    let mut td3 = Td3::new(
        11,
        &[1.0; 3],
        Td3Config {
            common: CommonConfig { batch_size: 50, ..CommonConfig::default() },
            ..Td3Config::default()
        },
        0,
    )
    .unwrap();
    let (ours, gemm, live) = allocs(&mut td3, &buf);
    assert!(gemm > 0, "the counter sees gemm's allocations");
    assert_eq!((ours, live), (0, 0), "TD3 train allocated");
    let mut ddpg = Ddpg::new(
        11,
        &[1.0; 3],
        DdpgConfig { common: CommonConfig { batch_size: 50, ..CommonConfig::default() } },
        0,
    )
    .unwrap();
    let (ours, _, live) = allocs(&mut ddpg, &buf);
    assert_eq!((ours, live), (0, 0), "DDPG train allocated");
}
