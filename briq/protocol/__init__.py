"""``briq step``'s protocol: messages, replies, and the controller as a pure ``handle``.

What a mode does of its own is its chapter's (:class:`Chapter`; the thesis' chapters
and the registry of modes are :mod:`briq.chapters`).
"""

from briq.protocol.chapter import Chapter, ChapterError, Setup
from briq.protocol.controller import (
    BAD_MESSAGE,
    Controller,
    ControllerParams,
    ControllerState,
    handle,
    parse,
)
from briq.protocol.messages import (
    MAX_LINE_BYTES,
    PROTOCOL_VERSION,
    EpisodeEnd,
    Hello,
    Message,
    ObservationMsg,
    ProtocolError,
    decode_line,
    message_to_dict,
    parse_message,
    parse_observation,
    parse_with,
)
from briq.protocol.replies import (
    decision_reply,
    episode_end_reply,
    error_reply,
    explanation_to_dict,
    hello_reply,
    parse_reply,
)

__all__ = [
    "BAD_MESSAGE",
    "MAX_LINE_BYTES",
    "PROTOCOL_VERSION",
    "Chapter",
    "ChapterError",
    "Controller",
    "ControllerParams",
    "ControllerState",
    "EpisodeEnd",
    "Hello",
    "Message",
    "ObservationMsg",
    "ProtocolError",
    "Setup",
    "decision_reply",
    "decode_line",
    "episode_end_reply",
    "error_reply",
    "explanation_to_dict",
    "handle",
    "hello_reply",
    "message_to_dict",
    "parse",
    "parse_message",
    "parse_observation",
    "parse_reply",
    "parse_with",
]
