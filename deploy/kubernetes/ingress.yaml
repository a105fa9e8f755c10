# Optional: the ingress-nginx controller, with cookie affinity, so that
# GET /v1/jobs/{id} reaches the replica that took the job (README "## Deploy").
# Set your host; other controllers have their own affinity settings.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: fm2cover
  labels:
    app.kubernetes.io/name: fm2cover
  annotations:
    nginx.ingress.kubernetes.io/affinity: cookie
    nginx.ingress.kubernetes.io/session-cookie-name: fm2cover-replica
    nginx.ingress.kubernetes.io/session-cookie-max-age: "1800"
    # Keep the affinity when the replica is gone: the job is gone with it
    # (404), rather than silently sending the client elsewhere.
    nginx.ingress.kubernetes.io/affinity-mode: persistent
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
