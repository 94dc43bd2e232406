"""Many runs: parameter sweeps with continuation (sweep), phase diagrams (phase),
a few variants side by side (family), the merge of two halos (merge), the
stability stress suite (stress) and run time against error (bench)."""
