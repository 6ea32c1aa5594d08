//! Robustness studies of a fixed controller: the vector-margin map over plant gain and delay
//! (Fig. 7) and parameter uncertainty against `1/|T0|` (Figs. 10 and 12). Each takes the
//! design's feedback controller and a nominal model, so `flexarm report` studies the very
//! controller that ran, and `flexarm analyze` the one its flags describe, or with
//! `--scene` the report's ([`scene`]: the one builder of a scene design's study). Every
//! study states the model it used (its source and parameters).

pub mod scene;
pub mod uncertainty;
pub mod vm_map;
