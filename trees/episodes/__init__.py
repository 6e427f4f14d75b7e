"""Episodes: every run recorded as MCAP files of ROS 2 messages, and datasets made from them.

:mod:`trees.episodes.recorder` writes one file per garment repetition into ``DIR/episodes/``
(and, with ``--ros``, publishes the same messages live); :mod:`trees.episodes.lerobot_export`
turns the episodes of runs into a LeRobot v3 dataset. ``docs/data.md`` lists the topics and
the dataset's features.
"""
