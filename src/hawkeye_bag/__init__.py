"""rosbag2 bags with MCAP storage without rosbag2: the writer, message definitions, the file layout."""
