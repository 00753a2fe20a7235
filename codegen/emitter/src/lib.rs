//! IR, interpreter, emitter.
