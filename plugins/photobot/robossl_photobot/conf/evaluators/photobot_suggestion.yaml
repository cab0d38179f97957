# Reference suggestion (section 6.3.2): recall@3 on queries from held-out scenes (all of a
# scene's photos out of the index), worded in other words than the labels; embedding alone vs
# + offline re-rank (and + chat re-rank when base_url is set, on the queries it answered).
photobot:
  suggestion:
    name: photobot.suggestion
    gallery: null        # a folder of images + JSON sidecars; null: generate into the cache
    num_images: 75       # the generated gallery (the dissertation's size)
    image_size: 96
    num_queries: 30
    query_objects: 2
    query_wording: paraphrase   # paraphrase | labels (the label words themselves)
    m: 16
    m_star: 3
    base_url: null       # an OpenAI-compatible endpoint; its key is read from $api_key_env
    chat_model: gpt-4
    api_key_env: OPENAI_API_KEY
    timeout_s: 20.0
    max_timeouts: 3      # consecutive endpoint timeouts after which it is not asked again
    backend: numpy       # numpy | faiss
