"""Around the core, not part of it: the scripts' command-line helpers (:mod:`.cli`), scripted
scenarios for tests and figures (:mod:`.scripted`: pick, hand off, place without an operator
model) and the benchmark scaffolding (:mod:`.bench`)."""
