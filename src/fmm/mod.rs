//! The eikonal solver (Fast Marching Method, 2D and 3D) and gradient descent on its arrival times.
