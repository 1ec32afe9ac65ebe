"""The scenario: its schema (aggregating every model's config section), its dispersions and its
size budget. Validated here, before anything is built (adcs.fly.build) or flown."""
