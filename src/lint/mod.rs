//! Checks on a parsed scene that go beyond what the parser enforces.
