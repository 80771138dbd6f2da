# Module eval
