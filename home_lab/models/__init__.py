"""HOME network parts: backbones, agent encoder, attention, heads, completion, baseline."""
