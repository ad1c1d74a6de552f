"""The ``seal-rig`` command line, the rig orchestration (``seal-rig run``) and the plots.

The top of the layer stack: may use the cores, the ROS adapters and the monitor.
"""
