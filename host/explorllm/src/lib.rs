//! The ExploRLLM method: Algorithm 1, training loop, evaluation, baselines, sweeps and reports.
