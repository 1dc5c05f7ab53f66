"""The pipeline: what smcgen does with laws and case studies -- the case registry (bundled case
studies and users' model files), generation policy (refusal on a failed condition), verification
semantics (C closed loop vs reference), scene runs and the report.  The CLI, bench, sweep and tune
are thin layers over it."""

__all__ = ["chattering", "firmware", "generate", "html_report", "inspect", "params", "plots", "registry",
           "resources", "run", "runstore", "scenes", "sections", "trajectory", "user", "verify"]
