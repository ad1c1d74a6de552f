"""The seal dynamics core: parameters, contact, the model and its compiled twin, runs, summaries.

Plain numpy / scipy / numba: never imports ROS, matplotlib or the monitor.
"""
