//! lanesprite runtime
