"""``briq step``'s protocol: messages, replies, and the controller as a pure ``handle``."""

from briq.protocol.controller import (
    BAD_MESSAGE,
    MODES,
    Controller,
    ControllerParams,
    ControllerState,
    handle,
    mode_config,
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
    "MODES",
    "PROTOCOL_VERSION",
    "Controller",
    "ControllerParams",
    "ControllerState",
    "EpisodeEnd",
    "Hello",
    "Message",
    "ObservationMsg",
    "ProtocolError",
    "decision_reply",
    "decode_line",
    "episode_end_reply",
    "error_reply",
    "explanation_to_dict",
    "handle",
    "hello_reply",
    "message_to_dict",
    "mode_config",
    "parse_message",
    "parse_reply",
]
