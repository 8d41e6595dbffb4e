//! The executor of `muplace sweep`: a pool of `--jobs` threads that run the cases and hand each outcome to the
//! store the moment it finishes; Ctrl-C stops the running cases; a progress bar on stderr.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};

use muplace_spec::{Cell, Column, SpecError, Sweep, SweepCase, SweepStore};

use super::store_failure;
use crate::cli::Failure;

/// A first Ctrl-C sets `cancel` (the running cases stop; their rows are not kept) and `interrupted`, and keeps the
/// journal; a second one ends the process at once.
fn on_ctrl_c(cancel: Arc<AtomicBool>, interrupted: Arc<AtomicBool>) {
    let _ = ctrlc::set_handler(move || {
        if interrupted.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        cancel.store(true, Ordering::SeqCst);
    });
}

/// The progress bar over every case of the sweep, `done` of them finished already.
fn progress_bar(total: u64, done: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(Some(total), indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} cases  eta {eta}  {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(done);
    bar
}

/// Run `todo` on `jobs` threads; each finished case (a row, or a failed row with its error) goes to the journal
/// at once. A Ctrl-C stops the running cases (their unfinished searches are not kept).
pub(super) fn run_cases(
    sweep: &Sweep,
    todo: &[&SweepCase],
    jobs: usize,
    store: &mut SweepStore,
) -> Result<(), Failure> {
    let cancel = Arc::new(AtomicBool::new(false));
    let interrupted = Arc::new(AtomicBool::new(false));
    on_ctrl_c(cancel.clone(), interrupted.clone());
    let total = sweep.cases.len() as u64;
    let bar = progress_bar(total, total - todo.len() as u64);
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let mut failure: Option<Failure> = None;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<(usize, Result<Vec<Cell>, SpecError>)>();
        for _ in 0..jobs.min(todo.len()) {
            let tx = tx.clone();
            let (next, stop, cancel) = (&next, &stop, cancel.clone());
            scope.spawn(move || {
                while !stop.load(Ordering::SeqCst) {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(case) = todo.get(i) else { break };
                    let result = case.run(Some(cancel.clone()), &mut |_| ControlFlow::Continue(()));
                    if tx.send((i, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (i, result) in rx {
            let case = todo[i];
            if interrupted.load(Ordering::SeqCst) || failure.is_some() {
                stop.store(true, Ordering::SeqCst);
                continue; // a cancelled search is not a result
            }
            let outcome = result.map_err(|e| case_error(case, &e));
            let message = match &outcome {
                Ok(_) => None,
                Err(e) => Some(format!("failed: {e}")),
            };
            match store.record(case, outcome) {
                Ok(row) => {
                    let message = message.unwrap_or_else(|| mu_v_message(store.columns(), &row));
                    if bar.is_hidden() {
                        eprintln!(
                            "muplace sweep: case {} done ({}/{total}): {message}",
                            case.index,
                            bar.position() + 1
                        );
                    } else if message.starts_with("failed") {
                        bar.println(format!("muplace sweep: case {} {message}", case.index));
                    }
                    bar.set_message(format!("case {}: {message}", case.index));
                    bar.inc(1);
                }
                Err(e) => {
                    failure = Some(store_failure(&e));
                    stop.store(true, Ordering::SeqCst);
                    cancel.store(true, Ordering::SeqCst);
                }
            }
        }
    });
    bar.finish_and_clear();
    let done = store.rows(sweep).len();
    if interrupted.load(Ordering::SeqCst) {
        let mut f = Failure::usage(format!(
            "interrupted: {done} of {} cases are done and kept in `{}`; run the same command again to resume",
            sweep.cases.len(),
            store.journal().display()
        ));
        f.code = 130;
        return Err(f);
    }
    if let Some(f) = failure {
        eprintln!(
            "muplace sweep: stopped; {done} of {} cases are done and kept in `{}`: rerun to resume",
            sweep.cases.len(),
            store.journal().display()
        );
        return Err(f);
    }
    Ok(())
}

/// A failed case's message, naming the case when the error does not say it.
fn case_error(case: &SweepCase, e: &SpecError) -> String {
    match e {
        SpecError::Run { message } => format!("{}: {message}", case.name),
        other => other.to_string(),
    }
}

fn mu_v_message(columns: &[Column], row: &[Cell]) -> String {
    let at = |name: &str| columns.iter().position(|c| c.name == name).and_then(|i| row.get(i));
    let objective = muplace_spec::objective_column(columns);
    let label = if objective == "mu_v" { "μ_v" } else { "value" };
    match (at(objective), at("feasible")) {
        (Some(Cell::Float(mu)), Some(Cell::Bool(feasible))) => {
            format!("{label} {mu:.4}{}", if *feasible { "" } else { " (infeasible)" })
        }
        _ => String::new(),
    }
}
