//! Multi-mode trajectory optimisation: modes, phases, transitions and
//! collocation transcription into an NLP.
