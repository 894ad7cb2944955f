//! Degenerate phases: a phase is *stuck* when its policy has stopped changing, judged from
//! what every run records and independent of the return's scale (docs/metrics.md, "Stuck
//! phases"). A stuck phase is shown and counted apart, never dropped silently.

use tb_results::train_log::RunTrainRow;
use tb_results::EvalRow;

/// Which observation made a phase stuck.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// The actor's gradient norm is exactly 0 in every train.csv row over the last
    /// evaluations: the output layer's tanh is saturated on every sampled state, so the actor
    /// cannot learn.
    DeadActor,
    /// The last evaluations are bitwise identical, episode by episode, while the episodes end
    /// before the phase's longest (a policy that keeps every episode alive to the time limit
    /// of a survival reward scores the same by construction and is not stuck).
    FrozenEvaluations,
}

impl Rule {
    /// The rule in a few words, for tables.
    pub fn words(self) -> &'static str {
        match self {
            Rule::DeadActor => "actor gradient exactly 0",
            Rule::FrozenEvaluations => "evaluations identical",
        }
    }
}

/// A stuck phase: the rule that found it and the phase step from which it holds (the first
/// of the identical evaluations, or of the evaluations over whose training the gradient was 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stuck {
    /// The rule.
    pub rule: Rule,
    /// Phase step from which it holds.
    pub since: u64,
}

/// One evaluation: its phase step and its episodes' (return bits, length).
type Evaluation = (u64, Vec<(u64, u32)>);

fn evaluations<'a>(rows: impl IntoIterator<Item = &'a EvalRow>, phase: &str) -> Vec<Evaluation> {
    let mut out: Vec<Evaluation> = Vec::new();
    for r in rows.into_iter().filter(|r| r.phase == phase) {
        match out.iter_mut().find(|e| e.0 == r.phase_step) {
            Some(e) => e.1.push((r.ret.to_bits(), r.length)),
            None => out.push((r.phase_step, vec![(r.ret.to_bits(), r.length)])),
        }
    }
    out.sort_by_key(|e| e.0);
    for e in &mut out {
        e.1.sort_unstable();
    }
    out
}

/// Whether phase `phase` of a run (its evaluation and train.csv rows) ends stuck, judged on its
/// last `k` evaluations (`k >= 2`); `None` with fewer evaluations.
pub fn phase(evals: &[EvalRow], train: &[RunTrainRow], phase: &str, k: usize) -> Option<Stuck> {
    let ev = evaluations(evals, phase);
    let k = k.max(2);
    if ev.len() < k {
        return None;
    }
    let first_of_tail = ev[ev.len() - k].0;
    // Training after the first of the last k evaluations, to the phase's end.
    let grads: Vec<f64> = train
        .iter()
        .filter(|t| t.phase == phase && t.row.phase_step > first_of_tail)
        .filter_map(|t| t.row.actor_grad_norm)
        .collect();
    let mut found: Vec<Stuck> = Vec::new();
    if !grads.is_empty() && grads.iter().all(|g| *g == 0.0) {
        // From the first evaluation after which every logged gradient is 0.
        let mut since = first_of_tail;
        for e in ev[..ev.len() - k].iter().rev() {
            let zero = train
                .iter()
                .filter(|t| t.phase == phase && t.row.phase_step > e.0 && t.row.phase_step <= since)
                .filter_map(|t| t.row.actor_grad_norm)
                .all(|g| g == 0.0);
            if !zero {
                break;
            }
            since = e.0;
        }
        found.push(Stuck { rule: Rule::DeadActor, since });
    }
    let last = &ev[ev.len() - 1].1;
    let longest = ev.iter().flat_map(|e| e.1.iter().map(|x| x.1)).max().unwrap_or(0);
    let survives = last.iter().all(|x| x.1 == longest);
    if !survives && ev[ev.len() - k..].iter().all(|e| &e.1 == last) {
        let same = ev.iter().rev().take_while(|e| &e.1 == last).count();
        found.push(Stuck { rule: Rule::FrozenEvaluations, since: ev[ev.len() - same].0 });
    }
    // Both may hold: the one that shows it earlier.
    found.into_iter().min_by_key(|s| s.since)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tb_results::train_log::TrainRow;

    fn eval(step: u64, episodes: &[(f64, u32)]) -> Vec<EvalRow> {
        episodes
            .iter()
            .enumerate()
            .map(|(i, &(ret, length))| EvalRow {
                run: "r".into(),
                algorithm: "td3".into(),
                seed: 0,
                experiment: "e".into(),
                condition: "c".into(),
                phase: "pre".into(),
                env: "Hopper-v5".into(),
                changes: String::new(),
                phase_step: step,
                global_step: step,
                episode: i,
                ret,
                length,
            })
            .collect()
    }

    fn train(step: u64, grad: Option<f64>) -> RunTrainRow {
        RunTrainRow {
            phase: "pre".into(),
            global_step: step,
            row: TrainRow {
                phase_step: step,
                episodes: 1,
                iterations: 1000,
                actor_grad_norm: grad,
                steps_per_s: 1.0,
                ..TrainRow::default()
            },
        }
    }

    fn evals(list: &[(u64, &[(f64, u32)])]) -> Vec<EvalRow> {
        list.iter().flat_map(|(s, e)| eval(*s, e)).collect()
    }

    const START: &[(f64, u32)] = &[(36.7, 66), (38.9, 69)];
    const STUCK: &[(f64, u32)] = &[(4.43, 10), (4.41, 10)];

    #[test]
    fn identical_evaluations_short_of_the_longest_episode_are_stuck() {
        let e = evals(&[(0, START), (10, STUCK), (20, STUCK), (30, STUCK)]);
        assert_eq!(
            phase(&e, &[], "pre", 3),
            Some(Stuck { rule: Rule::FrozenEvaluations, since: 10 })
        );
        // Two identical evaluations are not three.
        let e = evals(&[(0, START), (10, START), (20, STUCK), (30, STUCK)]);
        assert_eq!(phase(&e, &[], "pre", 3), None);
        // One episode differing in the last bit breaks it.
        let moved: &[(f64, u32)] = &[(4.43, 10), (f64::from_bits(4.41f64.to_bits() + 1), 10)];
        let e = evals(&[(0, START), (10, STUCK), (20, STUCK), (30, moved)]);
        assert_eq!(phase(&e, &[], "pre", 3), None);
        // Too few evaluations say nothing; another phase's rows are not read.
        assert_eq!(phase(&evals(&[(0, STUCK), (10, STUCK)]), &[], "pre", 3), None);
        assert_eq!(phase(&e, &[], "post", 3), None);
    }

    #[test]
    fn a_policy_surviving_to_the_time_limit_is_not_stuck() {
        let solved: &[(f64, u32)] = &[(1000.0, 1000), (1000.0, 1000)];
        let e = evals(&[(0, START), (10, solved), (20, solved), (30, solved)]);
        assert_eq!(phase(&e, &[], "pre", 3), None);
        let t: Vec<RunTrainRow> = (1..=30).map(|s| train(s, Some(0.3))).collect();
        assert_eq!(phase(&e, &t, "pre", 3), None);
    }

    #[test]
    fn a_zero_actor_gradient_over_the_last_evaluations_is_stuck() {
        let moving: Vec<EvalRow> =
            (0..4).flat_map(|i| eval(i * 10, &[(i as f64, 5), (i as f64 + 0.5, 6)])).collect();
        // Gradient 0 after step 5: the last 3 evaluations are 10, 20, 30; rows 11..=30 count.
        let t: Vec<RunTrainRow> =
            (1..=30).map(|s| train(s, Some(if s > 5 { 0.0 } else { 0.2 }))).collect();
        assert_eq!(phase(&moving, &t, "pre", 3), Some(Stuck { rule: Rule::DeadActor, since: 10 }));
        // A row without an actor update (None) does not count either way.
        let mut t2 = t.clone();
        t2[20].row.actor_grad_norm = None;
        assert_eq!(phase(&moving, &t2, "pre", 3).map(|s| s.rule), Some(Rule::DeadActor));
        // One non-zero row in the window is enough to learn.
        t2[25].row.actor_grad_norm = Some(1e-30);
        assert_eq!(phase(&moving, &t2, "pre", 3), None);
        // Zero from the start: since the first evaluation.
        let z: Vec<RunTrainRow> = (1..=30).map(|s| train(s, Some(0.0))).collect();
        assert_eq!(phase(&moving, &z, "pre", 3), Some(Stuck { rule: Rule::DeadActor, since: 0 }));
        // Both rules: the earlier start is shown (the gradient's on a tie).
        let frozen = evals(&[(0, START), (10, STUCK), (20, STUCK), (30, STUCK)]);
        assert_eq!(phase(&frozen, &t, "pre", 3), Some(Stuck { rule: Rule::DeadActor, since: 10 }));
        let late: Vec<RunTrainRow> =
            (1..=30).map(|s| train(s, Some(if s > 15 { 0.0 } else { 0.2 }))).collect();
        let frozen_late = evals(&[(0, START), (10, STUCK), (20, STUCK), (30, STUCK), (40, STUCK)]);
        let late: Vec<RunTrainRow> =
            late.into_iter().chain((31..=40).map(|s| train(s, Some(0.0)))).collect();
        assert_eq!(
            phase(&frozen_late, &late, "pre", 3),
            Some(Stuck { rule: Rule::FrozenEvaluations, since: 10 })
        );
    }
}
