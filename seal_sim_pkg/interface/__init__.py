"""What the rig's parts and its users agree on (no physics, no ROS).

The stream contract, the block format, parameter specifications and parameter files.
Imports only the standard library, numpy and PyYAML.
"""
