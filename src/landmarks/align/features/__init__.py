"""Feature backends: one module per learned local feature (``xfeat``), each a class whose
``features(img, mask) -> Features`` gives keypoint positions and descriptors that the aligners match and vote on
(``landmarks.align.local_features``). Their weights come from pinned wheels (``landmarks.detect.weights``), never
from the internet at run time."""
