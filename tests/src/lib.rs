//! Cross-crate integration and end-to-end tests of lanesprite: the core
//! against the std writer and the f64 reference, the CLI against real
//! footage, hostile packs, allocation counts. The tests are in `tests/`; the
//! scaffolding they share is the `lanesprite-testkit` crate.
