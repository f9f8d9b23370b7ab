"""One blueprint stream for every part of a split recording.

rerun-sdk 0.41 turns a blueprint into a stream of its own each time one is
sent (``rr.set_sinks(default_blueprint=...)``, ``rr.send_blueprint``), and that
stream's native memory is never given back: about 1.4 MB each time on this
project's layouts (measured: 100 ``set_sinks`` calls with a blueprint, +147 MB;
without one, +0.5 MB). A replay split every 1 000 frames sends one per part,
so a day-long replay grew by it without bound. `BlueprintSource` keeps one
blueprint stream and logs the layout to it again for each part, each time
into a fresh in-memory sink that the part's file sink takes as its default
blueprint: 50 parts, +2 MB.

It uses Rerun's bindings below the public API (`rerun.bindings.new_blueprint`,
``Blueprint._log_to_stream``, `rerun.bindings.set_sinks`): where they are not
what this version has, it falls back to the public ``rr.set_sinks`` (correct,
only leaky).
"""

from __future__ import annotations

import rerun as rr


class BlueprintSource:
    """Attach sinks to a recording with a blueprint, reusing one blueprint stream.

    Parameters
    ----------
    application_id : str
    blueprint : rerun.blueprint.BlueprintLike or None
    """

    def __init__(self, application_id: str, blueprint):
        self.application_id = application_id
        self.blueprint = blueprint
        self._stream = None
        self._private = blueprint is not None

    def set_sinks(self, sinks, recording: rr.RecordingStream) -> None:
        """``rr.set_sinks(*sinks, default_blueprint=blueprint, recording=recording)``."""
        if self.blueprint is None:
            rr.set_sinks(*sinks, recording=recording)
            return
        if self._private:
            try:
                storage = self._storage()
                rr.bindings.set_sinks(list(sinks), default_blueprint=storage,
                                      recording=recording.to_native())
                return
            except (AttributeError, TypeError):  # another rerun-sdk: the public way
                self._private = False
        rr.set_sinks(*sinks, default_blueprint=self.blueprint, recording=recording)

    def _storage(self):
        from rerun import bindings
        from rerun.recording_stream import RecordingStream

        if self._stream is None:
            self._stream = RecordingStream._from_native(bindings.new_blueprint(
                application_id=self.application_id, make_default=False,
                make_thread_default=False, default_enabled=True))
        stream = self._stream
        storage = stream.memory_recording().storage  # a fresh sink: this part's copy only
        stream.set_time("blueprint", sequence=0)
        self.blueprint.to_blueprint()._log_to_stream(stream)
        stream.flush()
        return storage
