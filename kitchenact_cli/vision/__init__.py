"""The vision stages: motion, segmentation, colour-histogram recognition, positions on the counter, and the enrolment of object models."""
