"""Behaviour-tree leaves: waiting on the operator, perception, proposal and motion."""
