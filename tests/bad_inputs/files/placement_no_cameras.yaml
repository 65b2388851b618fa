study: tiny
