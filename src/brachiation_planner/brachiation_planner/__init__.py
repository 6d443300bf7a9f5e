"""Brachiation planning: one swing from bar to bar (direct collocation, quasi-static baseline)
and the hang -> swing -> catch -> release -> settle state machine. ROS-free (numpy, scipy and
``brachiation_model`` only); the nodes wrap these cores."""
