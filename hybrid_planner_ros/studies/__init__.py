"""Studies over the simulator: generating the game's training data (datagen). The evaluation studies are
in eval/. This layer may import sim/ and game/; game/ never imports it (docs/architecture.md)."""
