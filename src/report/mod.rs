//! Reports over a batch: tier tables, figures and the failure gallery.

pub mod gallery;
