"""The least a reader can do: decode every colour frame of a recording, nothing else.

MCAP: the mcap reader's messages on the colour topic, each ``CompressedImage`` payload
(a ROS 1 message: header, format string, byte array) cut out and ``cv2.imdecode``-d. mp4:
``cv2.VideoCapture.read`` to the end. ``bench/bench_process.py`` runs this beside
``kitchenact run`` as the floor of a whole process.

    python bench/decode_only.py sample_videos/sessions/coffee.mcap [/camera/color/image_raw/compressed]
"""

import struct
import sys

import cv2
import numpy as np

path = sys.argv[1]
frames = 0
if path.endswith(".mcap"):
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        topics = sys.argv[2:] or None
        for _, channel, message in make_reader(stream).iter_messages(topics=topics):
            if not channel.topic.endswith("compressed"):
                continue
            data = message.data
            at = 16 + struct.unpack_from("<I", data, 12)[0]  # header: seq, stamp, frame_id
            at += 8 + struct.unpack_from("<I", data, at)[0]  # format string, array length
            image = cv2.imdecode(np.frombuffer(data, np.uint8, offset=at), cv2.IMREAD_COLOR)
            frames += image is not None
else:
    capture = cv2.VideoCapture(path)
    while capture.read()[0]:
        frames += 1
print(frames)
