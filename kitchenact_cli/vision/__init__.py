"""The vision stages: motion, segmentation, recognition, positions, enrolment.

Motion finds the static periods, segmentation the objects of a static snapshot, the
colour-histogram recognition names them, positions puts them on the counter, enrolment
makes the object models; ``geometry`` holds what they share (regions, boxes, outlines).
"""
