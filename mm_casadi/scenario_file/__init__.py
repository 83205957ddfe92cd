"""Scenario files: a robot, its task and a run described in TOML or JSON, read safely into a :class:`Scenario`."""
from .build import ScenarioRun, build_run
from .expressions import EXPRESSION_FUNCTIONS, ExpressionSyntaxError, parse_expression, parse_number
from .files import PAPER_SCENARIO, key_line, load_document, load_scenario, read_document, write_document
from .schema import resolve_document
from .splines import spline_trajectory

__all__ = ["ScenarioRun", "build_run", "parse_expression", "parse_number", "EXPRESSION_FUNCTIONS",
           "ExpressionSyntaxError",
           "load_scenario", "load_document", "read_document", "write_document", "key_line", "resolve_document",
           "spline_trajectory", "PAPER_SCENARIO"]
