//! Differential Evolution, generic over the objective.
