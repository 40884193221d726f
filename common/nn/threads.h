#pragma once
/// @file
/// How many threads the nn products of this process use.

namespace cher::nn {

/// Splits the batched products (forward, input and weight gradients) of every Mlp in this
/// process across `threads` (≥ 1; 1, the default, runs them on the caller alone) by rows of their
/// results. Each result element is computed by the same operations in the same order whatever
/// the count, so every result is bit-identical to one thread's. The pool is created here, once;
/// call it between updates, never while a product runs.
/// @throws cher::Error when threads < 1 or a thread cannot be started.
void SetThreads(int threads);

/// The threads the products use.
int Threads();

}  // namespace cher::nn
