//! Fast Marching Square: corridor W0, velocity map W, flight level, arrival times and path.
