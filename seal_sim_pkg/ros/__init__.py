"""ROS 2 adapters of the simulator side.

The simulator and recorder nodes, the bag player, QoS profiles, block writing, the nodes as
processes and an in-process listener.

Thin: the physics is in ``core/``, the names and numbers of the streams in
``interface/contract.py``.
"""
