"""Objectness plugins: how much a proposal looks like one whole interaction element."""
