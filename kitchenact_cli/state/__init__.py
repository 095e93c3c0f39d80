"""The analysis of one static state (:func:`kitchenact_cli.state.stage.analyse_state`).

Its steps (steps.py, in the order of ``state.steps``) over the state's pieces (pieces.py):
consistency with the state before (consistency.py), the arm and skin tests (arms.py), the
colour splits (splits.py) and the joins (joins.py), then the object tracker that labels
the actions (actions.py), with the memory of the states before (memory.py). The lifted test
on moving frames is lift.py.
"""
