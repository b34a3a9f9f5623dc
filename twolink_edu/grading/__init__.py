"""Graded exercises: the checks their tests use, making exercises/ from solutions/, and grading a notebook."""
