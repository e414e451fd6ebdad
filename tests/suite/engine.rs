//! Engine agreement tests.
