"""Operators: a synthetic human model, a CSV replay, and the interface they share."""

from telescale.operator.base import BlockCommands, MasterCommand, Operator, Percept
from telescale.operator.replay import ReplayOperator, load_master_csv
from telescale.operator.synthetic import (
    MappingBelief,
    Participant,
    SyntheticOperator,
)

__all__ = [
    "BlockCommands",
    "MappingBelief",
    "MasterCommand",
    "Operator",
    "Participant",
    "Percept",
    "ReplayOperator",
    "SyntheticOperator",
    "load_master_csv",
]
