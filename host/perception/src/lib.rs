//! Detectors, the object-centric observation builder, the action mapping and the command interpreter.
