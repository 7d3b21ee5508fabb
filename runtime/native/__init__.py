"""Native layer: where generated code lives, its manifest, the C signature table, loading and building."""
