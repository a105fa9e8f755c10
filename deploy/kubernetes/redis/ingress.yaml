# The Redis backend's Ingress (in place of ../ingress.yaml): round robin, no
# affinity cookie; every replica serves every job.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: fm2cover
  labels:
    app.kubernetes.io/name: fm2cover
  annotations:
    # Request bodies up to FM2COVER_BODY_LIMIT (64 MiB).
    nginx.ingress.kubernetes.io/proxy-body-size: 64m
    nginx.ingress.kubernetes.io/proxy-read-timeout: "600"
spec:
  ingressClassName: nginx
  rules:
    - host: fm2cover.example.com
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: fm2cover
                port:
                  name: http
