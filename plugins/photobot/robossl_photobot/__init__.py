"""robossl chapter 6: PhotoBot, reference-guided robot photography (sections 6.3-6.4).

A user's scene is matched to a reference photo from a gallery (captions, sentence
embeddings, a re-ranker); semantic correspondences between the reference and the camera's
view give a PnP problem whose solution moves the arm-held camera until its view matches the
reference's layout.
"""
