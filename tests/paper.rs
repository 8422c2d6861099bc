//! Paper reproduction tests.
