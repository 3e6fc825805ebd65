"""Sub-commands of ``musclebench``; each module has ``register(subparsers)``."""
