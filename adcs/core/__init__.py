"""The ground floor: what every model and layer above shares and nothing here imports from above.

Errors and the schema base (loader: ConfigModel, FieldError, YAML with line marks), units (the
one conversion point), attitude (quaternions [e1 e2 e3 eta]), batching, counter-based noise,
channel specifications, piecewise-constant schedules, the recorded-signal container, and the
on-disk caches (compiled kernels, derived set-up results).
"""
