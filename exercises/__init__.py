"""The student exercises, as ``twolink-edu exercises`` makes them from ``solutions/``: one folder each, its notebook
and the public tests ``grader.check`` runs. The package ships this folder as its data ``twolink_edu.exercises``, and
``twolink-edu exercises --into DIR`` copies it into a course folder; the hidden tests stay in ``solutions/``."""
