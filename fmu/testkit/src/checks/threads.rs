//! No global mutable state: instances on threads against a sequential run.

#[allow(unused_imports)]
use super::*;

/// Runs each scenario once sequentially and then all at once, each in its own thread
/// (repeated `rounds` times), and asserts bit-identical results: no global mutable state.
pub fn parallel_equals_sequential<T, F>(scenarios: &[F], rounds: usize)
where
    T: PartialEq + std::fmt::Debug + Send,
    F: Fn() -> T + Sync,
{
    let sequential: Vec<T> = scenarios.iter().map(|f| f()).collect();
    for round in 0..rounds {
        let results = Mutex::new(Vec::new());
        std::thread::scope(|s| {
            for (k, f) in scenarios.iter().enumerate() {
                let results = &results;
                s.spawn(move || {
                    let r = f();
                    results.lock().expect("no poisoning").push((k, r));
                });
            }
        });
        let mut parallel = results.into_inner().expect("no poisoning");
        parallel.sort_by_key(|(k, _)| *k);
        let parallel: Vec<T> = parallel.into_iter().map(|(_, r)| r).collect();
        assert!(
            parallel == sequential,
            "round {round}: parallel runs differ from sequential ones"
        );
    }
}
