"""What the controller publishes about the policy besides its targets: GRU state and μ̂.

`~/hidden_state` (std_msgs/Float32MultiArray, layout layer x unit; with `publish_hidden`) is for
analysis; `~/ground_estimate` (sensor_msgs/JointState used as a stamped named vector, names =
the export's estimator outputs) exists only for a policy with a ground estimator.
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, MultiArrayDimension

from anymal_ros.raw_messages import CountedPublisher, RawTemplate


class PolicyOutputs:
    """The optional publishers; `publish(t_ns)` after each policy step."""

    def __init__(
        self, node: Node, policy: object, qos: QoSProfile, hidden_topic: str | None,
        estimate_topic: str,
    ) -> None:  # fmt: skip
        self.policy = policy
        self.pub_hidden = (
            CountedPublisher(node, Float32MultiArray, hidden_topic, qos) if hidden_topic else None
        )
        self.msg_hidden = Float32MultiArray()
        self.pub_estimate, self.raw_estimate = None, None
        outputs = list(policy.estimator_outputs)
        if outputs:
            self.pub_estimate = CountedPublisher(node, JointState, estimate_topic, qos)
            self.raw_estimate = RawTemplate(
                JointState(name=outputs, position=np.zeros(len(outputs))), {"position": "position"}
            )

    @property
    def publishers(self) -> list[CountedPublisher]:
        return [x for x in (self.pub_hidden, self.pub_estimate) if x is not None]

    def publish_estimate(self, t_ns: int) -> None:
        """~/ground_estimate of this tick (nothing for a policy without an estimator)."""
        estimate = self.policy.ground_estimate
        if self.pub_estimate is None or estimate is None:
            return
        self.raw_estimate.set_stamp(t_ns)
        self.raw_estimate.views["position"][:] = list(estimate.values())
        self.pub_estimate.publish(self.raw_estimate.data())

    def publish_hidden(self) -> None:
        """The GRU state after this tick (with `publish_hidden`; nothing for an MLP policy)."""
        h = self.policy.hidden_state
        if self.pub_hidden is None or h is None:
            return
        if not self.msg_hidden.layout.dim:
            gru = self.policy.metadata.get("gru") or {}
            layers = int(gru.get("layers", 1))
            units = h.size // max(layers, 1)
            self.msg_hidden.layout.dim = [
                MultiArrayDimension(label="layer", size=layers, stride=h.size),
                MultiArrayDimension(label="unit", size=units, stride=units),
            ]
        self.msg_hidden.data = h.astype(np.float32)
        self.pub_hidden.publish(self.msg_hidden)
