# Copyright 2026 visionpf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
A managed node whose ``change_state`` service refuses what its state machine cannot take.

rclpy 7.1's ``LifecycleNode`` looks a request's label up among the transitions of the current
state (an unknown label: success false), but hands a bare transition id straight to
``rcl_lifecycle_trigger_transition_by_id``: an id that is not valid from the current state
raises ``RCLError: Transition is not registered`` out of the service callback, through the
executor, and ends the process (a motor driver then holds the last torque). Here the service
checks the request against the current state's transitions first and answers success false,
with one warning naming what was asked and what the state allows; the node stays in its state.

Also what any managed node of the package does the same way: ``start()`` (``--autostart``),
shutdown from any state as deactivate-then-cleanup, ``destroy_entities`` for what a transition
releases, and ``lifecycle_state`` read from the state machine.
"""
from __future__ import annotations

from typing import Any

from lifecycle_msgs.srv import ChangeState
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rclpy.timer import Timer


class ManagedNode(LifecycleNode):
    """A ``LifecycleNode`` that survives any ``ChangeState`` request (see the module docstring)."""

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        # Service.callback is what both executors call with (request, response).
        service = self._service_change_state
        self._take_change_state = service.callback
        service.callback = self._on_change_state

    def start(self) -> None:
        """Configure and activate now (``--autostart``)."""
        self.trigger_configure()
        self.trigger_activate()

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Shut down from any primary state: deactivate if active, then clean up."""
        if state.label == "active":
            self.on_deactivate(state)
        if state.label in ("active", "inactive"):
            self.on_cleanup(state)
        return TransitionCallbackReturn.SUCCESS

    def destroy_entities(self, *entities: Any) -> None:
        """Destroy timers, subscriptions and publishers (a transition's releases; None: skip)."""
        for entity in entities:
            if isinstance(entity, Timer):
                self.destroy_timer(entity)
            elif isinstance(entity, Subscription):
                self.destroy_subscription(entity)
            elif isinstance(entity, Publisher):
                self.destroy_publisher(entity)

    @property
    def lifecycle_state(self) -> str:
        """Return the primary state: unconfigured, inactive, active or finalized."""
        return self._state_machine.current_state[1]

    @property
    def available_transitions(self) -> dict[int, str]:
        """Return the transitions valid from the current state: id -> label."""
        return {t[0]: t[1] for t in self._state_machine.available_transitions}

    def _on_change_state(self, request: ChangeState.Request,
                         response: ChangeState.Response) -> ChangeState.Response:
        transition, available = request.transition, self.available_transitions
        valid = (transition.label in available.values() if transition.label
                 else transition.id in available)
        state = self._state_machine.current_state[1]
        if not valid:
            asked = (f"label {transition.label!r}" if transition.label
                     else f"id {transition.id}")
            allowed = ", ".join(f"{label} ({tid})" for tid, label in sorted(available.items()))
            self.get_logger().warning(
                f"change_state refused: transition {asked} is not valid from state {state} "
                f"(valid: {allowed or 'none'}); staying {state}")
            response.success = False
            return response
        try:
            return self._take_change_state(request, response)
        except _rclpy.RCLError as exc:  # the state machine refused after all
            self.get_logger().error(f"change_state from {state} failed: {exc}")
            response.success = False
            return response
