"""Blinded side-by-side user studies of two motion generators (``motionkit study make`` / ``score``).

``make_study`` pairs the clips two methods share, renders each pair side by side
with its music in both left/right orders, and writes a static page (forced
choices, attention checks, a download-answers button) beside a separate
unblinding key; ``score_study`` turns the raters' answers files into win rates
with binomial intervals, sign tests, consistency and exclusions
(``docs/user_study.md``).  Importing it imports neither matplotlib nor scipy.
"""

from .questions import BUILTIN_QUESTIONS, Question, parse_questions
from .plan import StudyClip, StudyPlan, StudyTrial, StudyVideo, plan_study
from .rater_order import rater_plan, valid_rater
from .answers import AnswersError, read_answers, read_key
from .make import StudyFolder, make_study
from .score import score_study, win_rate
from .report import format_score, paper_table

__all__ = [
    "BUILTIN_QUESTIONS",
    "Question",
    "parse_questions",
    "StudyClip",
    "StudyPlan",
    "StudyTrial",
    "StudyVideo",
    "plan_study",
    "rater_plan",
    "valid_rater",
    "AnswersError",
    "read_answers",
    "read_key",
    "StudyFolder",
    "make_study",
    "score_study",
    "win_rate",
    "format_score",
    "paper_table",
]
