//! The headless stepping API.
