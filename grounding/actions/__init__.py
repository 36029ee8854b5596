"""Actions (Eq 15-22): motor babbling, action data, thresholds, contexts, control laws, pushability."""

from grounding.actions.action_data import (
    Steps,
    TickLog,
    TickRecorder,
    steps_from_log,
    tick_log_from_kb,
)
from grounding.actions.babbling import DRIVES, TURNS, Babbler
from grounding.actions.contexts import SearchConfig, search_context
from grounding.actions.control_law import ControlLawDriver
from grounding.actions.learning import (
    ActionLearning,
    LearnedAction,
    LearningConfig,
    Threshold,
    learn_actions,
    parzen_threshold,
)
from grounding.actions.pushability import PushEpisodes, push_episodes, push_records

__all__ = [
    "ActionLearning",
    "Babbler",
    "ControlLawDriver",
    "DRIVES",
    "LearnedAction",
    "LearningConfig",
    "PushEpisodes",
    "SearchConfig",
    "Steps",
    "TURNS",
    "Threshold",
    "TickLog",
    "TickRecorder",
    "learn_actions",
    "parzen_threshold",
    "push_episodes",
    "push_records",
    "search_context",
    "steps_from_log",
    "tick_log_from_kb",
]
