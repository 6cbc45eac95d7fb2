//! `Reward::evaluate_sequences` against the same sequences evaluated one
//! step at a time, the carried states fed back by hand, on both backends.

use proptest::prelude::*;
use rewardc::ir::{Batch, Column, StateColumn};
use rewardc::{Backend, Reward};

/// A latch and a counter over the goal `g`, and a sum over `x` alone,
/// which the tests give from the batch at every step.
const SRC: &str = "reward r
input x: scalar
input g: scalar
state near: bool init false next near or abs(x - g) < 0.25
state count: scalar init 0 next if abs(x - g) < 0.5 then count + 1 else count
state total: scalar init 0 next total + x
term t = if next.near then 1 else 0
term c = 0.1 * count + 0.01 * total
";

/// The reference: each sequence on its own, one step at a time, `near` and
/// `count` fed back, `total` read from `given` (time-major like the batch).
fn stepwise(
    reward: &Reward,
    x: &[f64],
    g: &[f64],
    given: &[f64],
    lengths: &[usize],
) -> Vec<(f64, u8, f64)> {
    let b = lengths.len();
    lengths
        .iter()
        .enumerate()
        .map(|(s, &len)| {
            let (mut near, mut count) = (vec![0u8], vec![0.0]);
            let mut last = (0.0, 0, 0.0);
            for t in 0..len {
                let row = t * b + s;
                let columns = vec![
                    Column::Scalar(&x[row..=row]),
                    Column::Scalar(&g[row..=row]),
                    Column::Bool(&near),
                    Column::Scalar(&count),
                    Column::Scalar(&given[row..=row]),
                ];
                let ev = reward.evaluate(&Batch { n: 1, columns }).unwrap();
                let (StateColumn::Bool(n), StateColumn::Lanes(c)) = (&ev.states[0], &ev.states[1])
                else {
                    panic!("state kinds")
                };
                near = n.clone();
                count = c.clone();
                last = (ev.total[0], near[0], count[0]);
            }
            last
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn sequences_equal_their_steps(
        mut lengths in prop::collection::vec(1usize..8, 1..6),
        seed in any::<u64>(),
    ) {
        lengths.sort_unstable_by(|a, b| b.cmp(a));
        let (b, steps) = (lengths.len(), lengths[0]);
        // Deterministic values from the seed (a small LCG).
        let mut state = seed | 1;
        let mut draw = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = b * steps;
        let x: Vec<f64> = (0..n).map(|_| draw()).collect();
        let g: Vec<f64> = (0..n).map(|_| draw()).collect();
        let given: Vec<f64> = (0..n).map(|_| draw()).collect();
        // Garbage in the carried columns after step 0: they must not be read.
        let near: Vec<u8> = (0..n).map(|r| u8::from(r >= b)).collect();
        let count: Vec<f64> = (0..n).map(|r| if r < b { 0.0 } else { 1e9 }).collect();
        let compiled = rewardc::compile("r.reward", SRC).unwrap();
        for backend in Backend::ALL {
            let reward = Reward::new(compiled.program().clone(), *backend).unwrap();
            let batch = Batch {
                n,
                columns: vec![
                    Column::Scalar(&x),
                    Column::Scalar(&g),
                    Column::Bool(&near),
                    Column::Scalar(&count),
                    Column::Scalar(&given),
                ],
            };
            let mut ev = rewardc::Evaluation::zeros(reward.program(), b);
            reward.evaluate_sequences(&batch, &lengths, &[0, 1], &mut ev.outputs()).unwrap();
            let want = stepwise(&reward, &x, &g, &given, &lengths);
            let (StateColumn::Bool(near_out), StateColumn::Lanes(count_out)) = (&ev.states[0], &ev.states[1]) else {
                panic!("state kinds")
            };
            for (s, w) in want.iter().enumerate() {
                prop_assert_eq!(ev.total[s].to_bits(), w.0.to_bits(), "{} sequence {}", backend, s);
                prop_assert_eq!(near_out[s], w.1);
                prop_assert_eq!(count_out[s].to_bits(), w.2.to_bits());
            }
        }
    }
}

#[test]
fn lengths_that_increase_or_do_not_fit_are_refused() {
    let compiled = rewardc::compile("r.reward", SRC).unwrap();
    let reward = Reward::new(compiled.program().clone(), Backend::Interp).unwrap();
    let (x, near) = (vec![0.0; 4], vec![0u8; 4]);
    let batch = Batch {
        n: 4,
        columns: vec![
            Column::Scalar(&x),
            Column::Scalar(&x),
            Column::Bool(&near),
            Column::Scalar(&x),
            Column::Scalar(&x),
        ],
    };
    let mut ev = rewardc::Evaluation::zeros(reward.program(), 2);
    let err = reward
        .evaluate_sequences(&batch, &[1, 2], &[0], &mut ev.outputs())
        .unwrap_err();
    assert!(err.to_string().contains("must not increase"), "{err}");
    let err = reward
        .evaluate_sequences(&batch, &[3, 1], &[0], &mut ev.outputs())
        .unwrap_err();
    assert!(err.to_string().contains("need 6"), "{err}");
    let err = reward
        .evaluate_sequences(&batch, &[2, 0], &[0], &mut ev.outputs())
        .unwrap_err();
    assert!(err.to_string().contains("at least one step"), "{err}");
    reward
        .evaluate_sequences(&batch, &[2, 2], &[0, 1], &mut ev.outputs())
        .unwrap();
}
