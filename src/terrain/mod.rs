//! The grid map: indexing, DEM readers, synthetic terrain, obstacles, georeferencing.
