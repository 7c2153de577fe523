//! cdpr facade
