"""Property-based fuzz tests (hypothesis): bad files, bad poses, bad wrenches.

The invariant everywhere: a correct answer or a typed, readable error; never
another exception type, a NaN or a hang. ``scripts/fuzz_campaign.py`` runs the
same properties with a large budget (profile ``campaign``).
"""
