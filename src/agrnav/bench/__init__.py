"""Benchmarks that produce the paper's tables: the navigation benchmark (Table 1), its statistics and reports."""
