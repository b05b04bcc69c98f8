# host platform: the ccge command-line tool
