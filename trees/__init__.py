"""Behaviour trees of foldtree (Algorithm 1 of the paper) and the ``foldtree`` command line."""
