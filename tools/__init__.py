"""Research tools over the product: analyses that explain the benchmark's figures, run from a checkout
(``python -m tools.<name>``) and never installed with ``offroad-nav``."""
